"""eyehand.vision."""
