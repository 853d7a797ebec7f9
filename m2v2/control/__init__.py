"""The controllers: shared blocks (support geometry, stance and swing sub-controllers,
footstep geometry, gait vocabulary) and one subpackage per task (Fig. 2)."""
