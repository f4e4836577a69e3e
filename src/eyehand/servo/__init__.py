"""eyehand.servo."""
