"""Tile-wall inspection: grout lattice, tile faces, cracks, measurements, decisions.

>>> from eyehand.inspect import inspect_path
>>> result = inspect_path("wall.jpg", tile_size_mm=(100, 100))   # doctest: +SKIP
>>> result.to_dict()["tiles"][0]["decision"]                        # doctest: +SKIP
"""

from eyehand.inspect.pipeline import InspectConfig, inspect_image, inspect_path
from eyehand.inspect.result import ImageResult, TileResult

__all__ = ["InspectConfig", "ImageResult", "TileResult", "inspect_image", "inspect_path"]
