# Success-rate map over (phase, impulse) while balancing: phase 0 is the start of the weight
# transfer (balance_start 0.5 s), phase 1 is 3 s later; forward 0.1 s pulses.
name: balance_phase_grid
base: ../diagrams/balance_push.yaml
settle: 2.0
phase_clock: {start: 0.5, period: 3.0}
grid:
  push.phase: [0.0, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0]
  push.impulse: [10, 15, 20, 25, 30]
