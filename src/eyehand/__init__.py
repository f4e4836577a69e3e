"""eyehand: a toolkit that looks before it moves.

Subpackages: ``vision`` (shared detector stack), ``inspect`` (tile-wall crack inspection),
``datasets`` (synthetic generators, loaders, metrics), ``servo`` (visual servoing),
``robot`` (the 5-DOF arm), ``juggle`` (the pan-tilt juggler) and ``cli``.
"""

__version__ = "0.1.0"
