# One large field for four UAVs: a 7,000 x 6,000 ft (42 million ft²) DR that no UAV can image
# alone in its 1,800 s, beside two FRs. The paper's mTSP gives it to one UAV and sends the
# others straight to their final points; uavplan splits it into shares (SPEC §11). Also the
# large-DR speed benchmark (`uavplan bench plan --scenarios field`).
version: 1
name: field
roi: {width_ft: 20000, height_ft: 20000, cell_ft: 20}
terrain: {method: diamond-square, seed: 23, roughness: 0.5, min_ft: 0, max_ft: 600}
aircraft: {model: aerosonde, airspeed_fps: [55, 95], min_agl_ft: 300}
sensor: {view_angles_deg: [10, 20, 30], ring_weights: [1.0, 0.6, 0.3]}
# origin is nominal (the terrain is synthetic): the paper scenarios' place south-west of Ankara,
# only so that `uavplan export` can write latitudes and longitudes; it does not change the plan.
origin: {lat_deg: 39.8, lon_deg: 32.7, alt_amsl_ft: 3000}
regions:
  desired:
    - {id: F1, polygon: [[6500, 7000], [13500, 7000], [13500, 13000], [6500, 13000]]}
  forbidden:
    - {id: FR1, polygon: [[3000, 9000], [4500, 9000], [4500, 11000], [3000, 11000]]}
    - {id: FR2, polygon: [[15500, 9000], [17000, 9000], [17000, 11000], [15500, 11000]]}
uavs:
  - {id: UAV1, start: [1000, 1000, 1500], start_heading_deg: 45, start_airspeed_fps: 70,
     final: [1000, 1000, 1500], mission_time_s: 1800, min_drs: 0, max_drs: 4}
  - {id: UAV2, start: [19000, 1000, 1500], start_heading_deg: 315, start_airspeed_fps: 70,
     final: [19000, 1000, 1500], mission_time_s: 1800, min_drs: 0, max_drs: 4}
  - {id: UAV3, start: [19000, 19000, 1500], start_heading_deg: 225, start_airspeed_fps: 70,
     final: [19000, 19000, 1500], mission_time_s: 1800, min_drs: 0, max_drs: 4}
  - {id: UAV4, start: [1000, 19000, 1500], start_heading_deg: 135, start_airspeed_fps: 70,
     final: [1000, 19000, 1500], mission_time_s: 1800, min_drs: 0, max_drs: 4}
planner:
  seed: 1
  distance_method: visibility
  mtsp:      {population: 100, max_generations: 2000, same_result_limit: 200, turn_weight: 0.1}
  seed_path: {population: 50, elites: 3, mutation_rate: 0.05, max_generations: 100, same_result_limit: 15}
  final:     {population: 50, elites: 3, max_generations: 200, same_result_limit: 20, operator_repeats: 3}
  islands:   {per_uav: 2, migration_interval: 5, migrants: 2, topology: ring}
  weights:   {info: 1.0, force: 0.1, forbidden: 1.0, final_point: auto, energy: 0.01, adapt_every: 10, adapt_factor: 1.5}
