# The paper's fixed setting of its Fig. 10: sigma = 15 cells, t_s = 0.9, b = 5 cells.
# The paper does not give its cell size. These values apply them at a working
# resolution of 0.05 m, the cell size of the room-segmentation benchmark and the
# commonest ROS map resolution, so sigma = 15 x 0.05 = 0.75 m and b = 5 x 0.05 = 0.25 m.
# On a map of another resolution the metres are kept, not the cells.
# Labelling is the paper's: safe cells only, no fill, nothing fused, merged, split off or left out as clutter.
sigma: 0.75
safe_threshold: 0.9
bandwidth: 0.25
working_resolution: 0.05
weighting: standard   # the paper's literal eq. (6) is `weighting: literal`
unknown: occupied
labelling: safe
min_region_area: 0.0
clutter_area: 0.0
fusion_ratio: null
stem_ratio: null
sliver_width: null
