"""m2v2: capturability-based balance and walking control of the M2V2 humanoid in Drake.

Koolen, de Boer, Rebula, Goswami, Pratt, "Capturability-based analysis and control of legged
locomotion, Part 2: Application to M2V2, a lower-body humanoid", IJRR 2012.
"""

__version__ = "0.1.0"
