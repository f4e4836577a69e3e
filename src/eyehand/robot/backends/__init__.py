"""eyehand.robot.backends."""
