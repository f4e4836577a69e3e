"""eyehand.datasets."""
