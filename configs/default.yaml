# segmap's default parameters: one set for every map, lengths in metres, areas in m^2.
# See segmap/params.py for what each one does.
sigma: 0.5
safe_threshold: 0.4
bandwidth: 0.8
working_resolution: 0.1
weighting: standard
unknown: occupied
labelling: rooms
min_region_area: 2.0
clutter_area: 1.0
sliver_width: 0.2
fusion_ratio: 0.8
convexity_loss: 0.05
stem_ratio: 0.35
furniture_max_area: 20.0
