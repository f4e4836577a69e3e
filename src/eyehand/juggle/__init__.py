"""eyehand.juggle."""
