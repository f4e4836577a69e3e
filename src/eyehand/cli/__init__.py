"""eyehand.cli."""
