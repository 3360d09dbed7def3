# Events for paper-s1 (SPEC §14): two pop-up FRs across planned paths, a pop-up DR, a removal.
#
#   uavplan validate scenarios/paper-s1.yaml --events scenarios/paper-s1-popup.yaml
#
# An events file, not a scenario: it holds coordinates and ids only, so it also fits every
# variant of paper-s1 with the same regions and UAVs (paper-s1-wind). The planner learns of
# each event at its at_s (seconds of mission time).
#
# How the FRs were placed: the survey plan of
#   uavplan run scenarios/paper-s1.yaml --budget quick --seed 1 --planner survey --out /tmp/ev-s1
# (its `paths` table, results.load(run, "paths"), 0.1 s samples) was read for straight
# transits flown well after each FR's at_s, far from the start and final point (0, 0) and
# from every region, and a hexagon of about 450 ft radius was centred on one sample of each:
#   PFR1 (at_s 600): UAV2's transit DR12 -> DR9, sample t = 1290 s at (8088, 4910); that
#     survey path is inside PFR1 from 1284 s to 1296 s. At 600 s UAV2 is over DR11, 8,300 ft
#     away. Nearest region 850 ft off (DR8), (0, 0) 9,000 ft off.
#   PFR2 (at_s 900): UAV3's homeward transit DR3 -> final, sample t = 1620 s at (1056, 9029);
#     that survey path is inside PFR2 from 1614 s to 1627 s. At 900 s UAV3 is over DR7,
#     13,500 ft away. Nearest region 1,900 ft off, (0, 0) 8,600 ft off.
# PDR1 (at_s 450): 1.5 million ft² in the free area between DR4, DR10, DR12 and FR13 (at least
#   1,100 ft from every region), for the re-assignment to give to a UAV.
# FR13 (a scenario FR between DR13 and DR10) is lifted at 1000 s.
# The other paper-s1 plans (GA, other seeds) differ; a study drawing FRs across its own plans
# uses scenarios.events.random_events.
events:
  - {at_s: 450, add: {desired: {id: PDR1, polygon: [[11020, 9850], [11700, 10020], [12180, 9560], [12100, 8850], [11520, 8580], [10900, 8860], [10780, 9420]]}}}
  - {at_s: 600, add: {forbidden: {id: PFR1, polygon: [[7760, 5330], [8330, 5390], [8560, 4960], [8380, 4480], [7850, 4430], [7600, 4850]]}}}
  - {at_s: 900, add: {forbidden: {id: PFR2, polygon: [[760, 9440], [1330, 9480], [1530, 9060], [1380, 8600], [830, 8590], [600, 9000]]}}}
  - {at_s: 1000, remove: FR13}
