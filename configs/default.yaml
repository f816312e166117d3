# segmap's default parameters: one set for every map, lengths in metres.
# See segmap/params.py for what each one does.
sigma: 1.0
safe_threshold: 0.6
bandwidth: 1.5
working_resolution: 0.1
epsilon: 0.001
max_iterations: 500
min_region_area: 1.0
weighting: standard
fill: true
unknown: occupied
despeckle_area: 0.01
