# Monte Carlo of walking push recovery (issue: sweeps and robustness, item 4, "the same while
# walking"): diagrams/walk.yaml as it ships (the paper's gait, sensor noise and the walking
# estimator in the loop, the walking triggers' defaults), one 0.05 s push at the hips per case
# in a left swing (the right foot in stance), then ~3 steps (settle 3 s) to stay up.
# Per case: a random direction over the whole circle (0 forward, 90 = +y = outward, toward the
# swinging left leg), a random phase of that swing, an impulse up to 90 % of the walking
# envelope at that direction and phase, a sensor-noise seed, every link's mass and inertia off
# by up to +-10 % (a random robot per case; the controller's model stays nominal) and friction
# 0.6-1.0.
#
# phase_clock: the first left swing after 6 s of an unpushed run of walk.yaml (noise seed 0;
# `swing_timing(walk.yaml, [], 6.0)` of benchmarks/walking_push_recovery.py, 2026-12-20, with
# the single-support CoP timed to the landing: lift-off 7.418 s, touchdown 8.100 s; before it,
# 7.388 and 8.080 s), so push.phase is the same fraction of the swing as the
# envelope's phases. Other seeds and robots shift that swing by a few milliseconds. After 6 s
# rather than the envelope's swing after 3.5 s: the gait is steady by then, and the unpushed
# walk's own falls on some noise seeds (at 4.6-5.1 s, BUILD_NOTES.md "walk.yaml on other noise
# seeds") come before the push, where the benchmark counts them apart.
#
# envelope: BUILD_NOTES.md "Envelope while walking", 0.05 s pushes, **true-state figures**
# (measured with estimator.use_ground_truth_state on walk_push.yaml's settings; this spec runs
# the estimator, so its pushes can be past the estimated-state envelope). Outward and inward
# were measured at 20, 45 and 70 % of the swing; forward and backward at 45 % only, and that
# figure is used at every phase here (not measured at 20 and 70 %). Before 20 % and after 70 %
# the nearest measured phase's figure holds.
name: monte_carlo_walk
base: ../diagrams/walk.yaml
overrides:
  - "robot: {model_error: {mass_error: 0.1, inertia_error: 0.1}}"
  - "pushes: [{start: 7.5, duration: 0.05, impulse: 1.0}]"
settle: 3.0
phase_clock: {start: 7.418, period: 0.682}
envelope:
  direction_deg: [0.0, 90.0, 180.0, -90.0]
  phase: [0.2, 0.45, 0.7]
  impulse:
    - [5.0, 5.0, 5.0]      # forward (45 % only)
    - [4.0, 17.0, 11.0]    # outward
    - [10.0, 10.0, 10.0]   # backward (45 % only)
    - [5.0, 4.0, 7.0]      # inward
random:
  cases: 200
  seed: 2026
  draws:
    push.direction_deg: {uniform: [-180.0, 180.0]}
    push.phase: {uniform: [0.0, 1.0]}
    push.envelope_fraction: {uniform: [0.0, 0.9]}
    seed: {integers: [0, 1000000]}
    robot.model_error.seed: {integers: [0, 1000000]}
    robot.ground.friction: {uniform: [0.6, 1.0]}
