"""Pictures of scenes with moving bodies: PNG frames and MP4 (matplotlib Agg + imageio-ffmpeg)."""
