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
  # clutter
  clutter_area: {}
  # fusion
  fusion_ratio: {none: true}
  convexity_loss: {none: true}
  # stems
  stem_ratio: {none: true, max: 0.99}
  # slivers
  sliver_width: {none: true}
  # furniture
  furniture_max_area: {}

fixed:
  working_resolution: the working grid's cell size trades detail for speed (a finer grid is slower), not chosen by score
  weighting: the reading of the paper's mean-shift (standard or its eq. 6), not a tuned value
  labelling: what labels.png labels is the user's choice (rooms, free cells, or the paper's safe cells), not a tuned value
  unknown: what unknown cells mean is a property of the map, not of the benchmark

# The shapes the stages look for: constants of segmap's modules (module.NAME), fixed where they
# are defined, but chosen on this benchmark like the parameters, so they are swept too.
constants:
  clearance.COMPACT_CLUTTER: {}
  fusion.SURE_FUSION: {max: 1.0}
  fusion.ROOM_LIKE: {}
  fusion.FURNITURE_PASSAGE: {max: 1.0}
  stems.CORRIDOR: {}
  furniture.OUTLINE_SOLIDITY: {max: 1.0}
  furniture.OUTLINE_RECTANGULARITY: {max: 1.0}
  furniture.FURNITURE_ELONGATION: {}
