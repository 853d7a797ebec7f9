"""The walking task (Sec. 4.1, 4.3.2, 4.5, 5.2): command schedule, state machine, footstep
calculator and wiring."""
