# The paper's pushed walk (diagrams/walk_push.yaml: 15 N s to the left at 3.75, 8.73 and
# 13.71 s, each early in a left swing) with the estimator in the loop, over sensor-noise
# seeds: how often the whole 17 s run stays up. The estimator's noise moves the gait by tens
# of milliseconds against the pushes, and single runs of this scenario recover or fall from
# seed to seed, so a change to the walking controller is judged on the rate, not on one seed.
#
#     python -m m2v2 sweep sweeps/walk_push_seeds.yaml --workers 2     # ~10 min on 2 cores
name: walk_push_seeds
base: ../diagrams/walk_push.yaml
grid:
  seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19]
