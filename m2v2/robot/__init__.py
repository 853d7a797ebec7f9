"""The simulated M2V2: plant, actuators, sensors, disturbances and the experimenter's
instruments, built as one station (everything the controller does not own)."""
