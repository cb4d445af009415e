"""Online DEMOS synthesis (paper §3.3-3.4) in a perceived, changing scene.

:mod:`.synthesiser` runs the loop (and the paper's two baselines) over B bodies; its parts:
:mod:`.tick_inputs` (the networks' inputs from a live cloud), :mod:`.latent` (the latent motion
S̈_T), :mod:`.blending`, :mod:`.route_correction`, :mod:`.no_skating`, :mod:`.elevation_graph`
(A* routes on the perceived cloud), :mod:`.goals` (goal sampling and checks), :mod:`.body_joints`;
:mod:`.offline` and :mod:`.cli` synthesise whole motions.  Batch-first, world frame (z up).
"""
