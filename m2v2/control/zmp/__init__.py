"""The ZMP-preview walking baseline (Kajita et al. 2003; Tedrake et al. 2015): footsteps fixed
in advance, Drake's ZmpPlanner for the CoM, the same stance and swing sub-controllers as the
capturability-based walking controller, no step adjustment."""
