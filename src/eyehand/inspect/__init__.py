"""eyehand.inspect."""
