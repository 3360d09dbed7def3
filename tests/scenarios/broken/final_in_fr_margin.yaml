# expect: uavs[1].final: 62 ft from forbidden region FR2, inside its margin (regions.fr_margin_ft = 100 ft)
# A small scenario for tests and demos: 2 UAVs, 4 DRs, 2 FRs over a 6,000 ft square, 300 s missions.
version: 1
name: tiny
roi: {width_ft: 6000, height_ft: 6000, cell_ft: 20}
terrain: {method: diamond-square, seed: 7, roughness: 0.55, min_ft: 0, max_ft: 400}
aircraft: {model: aerosonde, airspeed_fps: [55, 95], min_agl_ft: 300}
sensor: {view_angles_deg: [10, 20, 30], ring_weights: [1.0, 0.6, 0.3]}
regions:
  desired:
    - {id: DR1, polygon: [[1200, 2600], [2000, 2500], [2200, 3200], [1500, 3500]]}
    - {id: DR2, polygon: [[2600, 4400], [3500, 4300], [3700, 5200], [2800, 5400]]}
    - {id: DR3, polygon: [[3400, 1100], [4300, 1000], [4500, 1800], [3600, 2000]]}
    - {id: DR4, polygon: [[4400, 3300], [5300, 3200], [5500, 4100], [4600, 4300]]}
  forbidden:
    - {id: FR1, polygon: [[2500, 2300], [3200, 2400], [3100, 3300], [2400, 3100]]}
    - {id: FR2, polygon: [[1000, 4000], [1700, 4100], [1600, 4800], [900, 4700]]}
uavs:
  - {id: UAV1, start: [0, 0, 1200], start_heading_deg: 20, start_airspeed_fps: 70,
     final: [0, 0, 1300], mission_time_s: 300, min_drs: 1, max_drs: 3, max_path_length_ft: 21000}
  - {id: UAV2, start: [0, 0, 1200], start_heading_deg: 70, start_airspeed_fps: 70,
     final: [1720, 4395, 1300], mission_time_s: 300, min_drs: 1, max_drs: 3, max_path_length_ft: 21000}
planner:
  seed: 1
  mtsp:      {population: 40, max_generations: 300, same_result_limit: 60, turn_weight: 0.1}
  seed_path: {population: 16, elites: 3, mutation_rate: 0.05, max_generations: 20, same_result_limit: 5}
  final:     {population: 16, elites: 3, max_generations: 20, same_result_limit: 5, operator_repeats: 3}
  islands:   {per_uav: 2, migration_interval: 5, migrants: 2, topology: ring}
  weights:   {info: 1.0, force: 0.1, forbidden: 1.0, final_point: auto, energy: 0.01, adapt_every: 5, adapt_factor: 1.5}
