"""Procedural scene-aware human motion at 30 FPS on the SMPL-X body model:
idle, walking along planned paths with planted feet, sitting down on seats,
lying down on beds, with ground-truth anchor states and phases."""
