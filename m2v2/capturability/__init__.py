"""Capturability: the 1-step capture region (Algorithm 1), N-step capture radii and regions,
and the planar geometry they need (Part 1; Part 2, Sec. 4.2)."""
