# The parameters a sweep on the benchmark would choose, and the values it chooses among.
#
# make eval's leave-one-map-out figures, tools/sweep.py and make ablation's plateau table read this
# list (tools/loo.py). When a parameter is added to or removed from segmap/params.py, it is added
# to or removed from this file, under `swept` or under `fixed`; nothing else changes. Every field of
# segmap.params.Params must be in exactly one of the two: a name of neither is reported, a name that
# Params no longer has stops the run.
#
# Each swept parameter takes the values `factors` times its value in configs/default.yaml (read at
# run time, so a new default moves its grid with it), rounded to 4 significant digits, or the
# `values` given; `none: true` adds null (the stage switched off), `max`/`min` clip to the
# parameter's range.

factors: [0.7, 0.85, 1.0, 1.15, 1.3]

swept:
  # clearance and mean-shift
  sigma: {}
  safe_threshold: {}
  bandwidth: {}
  # regions
  min_region_area: {}
  fill_order: {values: [clearance, geodesic]}
  # clutter
  clutter_area: {}
  clutter_elongation: {none: true}
  label_clutter: {values: [true, false]}
  # fusion
  fusion_ratio: {none: true}
  fusion_reach: {}
  convex_fusion_below: {none: true}
  convexity_loss: {}
  compact_elongation: {}
  # stems
  stem_ratio: {none: true, max: 0.99}
  stem_min_area: {}
  stem_elongation: {}
  # slivers
  sliver_width: {none: true}
  sliver_area: {}
  # furniture
  label_furniture: {values: [true, false]}
  outline_solidity: {max: 1.0}
  outline_rectangularity: {max: 1.0}
  furniture_door_margin: {}
  furniture_min_width: {}
  furniture_max_area: {}
  furniture_elongation: {}

fixed:
  working_resolution: the working grid's cell size trades detail for speed (a finer grid is slower), not chosen by score
  epsilon: numerical tolerance of the mean-shift's convergence
  max_iterations: numerical bound on a convergence path
  weighting: the reading of the paper's mean-shift (standard or its eq. 6), not a tuned value
  fill: the method labels all free space (false is the paper's safe cells only)
  unknown: what unknown cells mean is a property of the map, not of the benchmark
