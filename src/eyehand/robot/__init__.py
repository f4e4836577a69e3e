"""eyehand.robot."""
