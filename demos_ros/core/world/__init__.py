"""Synthetic world: procedural scenes, scans, signed distance fields, walkable
floor and path planning, moving obstacles and scenario presets."""
