"""The balancing task (Sec. 4.3.1, 5.1): its state machine, footstep calculator and wiring."""
