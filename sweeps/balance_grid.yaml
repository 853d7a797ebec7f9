# Success-rate map over (direction, impulse) while balancing on the left leg, 0.1 s pulses at
# 3.5 s: 7 directions x 6 impulses = 42 cases (about 10 min on 2 cores).
name: balance_grid
base: ../diagrams/balance_push.yaml
settle: 2.0
grid:
  push.direction_deg: [0, -15, -30, -45, -60, -75, -90]
  push.impulse: [10, 15, 20, 25, 30, 35]
