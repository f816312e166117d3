# segmap's default parameters: one set for every map, lengths in metres.
# See segmap/params.py for what each one does.
sigma: 0.5
safe_threshold: 0.4
bandwidth: 0.8
working_resolution: 0.1
epsilon: 0.001
max_iterations: 500
min_region_area: 2.0
weighting: standard
fill: true
unknown: occupied
clutter_area: 1.0
clutter_elongation: 2.0
label_clutter: true
label_furniture: true
outline_solidity: 0.75
outline_rectangularity: 0.9
furniture_door_margin: 0.4
furniture_min_width: 0.2
furniture_max_area: 20.0
furniture_elongation: 8.0
fill_order: clearance
fusion_ratio: 0.8
fusion_reach: 1.5
convex_fusion_below: 0.87
convexity_loss: 0.05
compact_elongation: 2.0
