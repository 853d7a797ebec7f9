# Monte Carlo of the balancing task over the whole circle (issue: sweeps and robustness,
# item 4): sweeps/monte_carlo_balance.yaml with the push's direction drawn over all 360 deg
# instead of the measured span 0..-90 deg (that spec and its 197/200 are kept as they are).
# Balancing on the left leg: 0 forward, +90 = +y = toward the stance (left) leg, -90 toward
# the lifted leg. Impulse up to 90 % of that direction's envelope, random start from the
# weight transfer on (balance_start 0.5 s) to 3.5 s, sensor noise (a random seed per case),
# every link's mass and inertia off by up to +-10 % (a random robot per case) and friction
# 0.6-1.0. The same seed and draw order as monte_carlo_balance.yaml: case i has that spec's
# case i's impulse fraction, start, seeds and friction, only its direction differs.
# The envelope: the 0.1 s pulse, every 30 deg, measured on 2026-12-20 at 2.5 N s resolution
# (BUILD_NOTES.md "The balancing envelope all round"; `python benchmarks/push_recovery.py
# --workers 1 --high 40 --iterations 4 --directions 0,30,...,330 --durations 0.1`), on the
# nominal robot with the estimator in the loop.
name: monte_carlo_balance_all_round
base: ../diagrams/balance_push.yaml
overrides:
  - "robot: {model_error: {mass_error: 0.1, inertia_error: 0.1}}"
settle: 2.0
envelope:
  direction_deg: [0.0, 30.0, 60.0, 90.0, 120.0, 150.0, 180.0, -150.0, -120.0, -90.0, -60.0, -30.0]
  impulse: [22.5, 12.5, 7.5, 5.0, 7.5, 12.5, 25.0, 30.0, 30.0, 30.0, 25.0, 32.5]
random:
  cases: 200
  seed: 2026
  draws:
    push.direction_deg: {uniform: [-180.0, 180.0]}
    push.envelope_fraction: {uniform: [0.0, 0.9]}
    push.start: {uniform: [0.5, 3.5]}
    seed: {integers: [0, 1000000]}
    robot.model_error.seed: {integers: [0, 1000000]}
    robot.ground.friction: {uniform: [0.6, 1.0]}
