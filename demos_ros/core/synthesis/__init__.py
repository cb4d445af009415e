"""Motion synthesis (paper §3.4): the latent motion S̈_T, its time-variant blending with each new
hypothesis Ŝ_T, the A*-guided route correction and the no-skating translation.

Modules: :mod:`.latent` (LatentMotion), :mod:`.blending`, :mod:`.route_correction`,
:mod:`.no_skating`.  Pure numpy, batch-first (B bodies, K = HORIZON frames), world frame (z up).
"""
