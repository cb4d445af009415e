"""SMPL-X bodies: joint table, procedural stand-in model, world-frame body layer,
anchor part vertex sets and the VPoser-style pose prior.

Modules (imported explicitly; this package imports nothing heavy itself):
``joints`` (55-joint kinematic tree), ``standin`` (the generated model),
``model`` (``BodyModel``: batched forward in the REP-103 world frame),
``parts`` (anchor vertex ids), ``prior`` (VPoser).
"""
