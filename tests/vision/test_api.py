"""The package's public names: everything in __all__ exists, and importing stays light."""

import subprocess
import sys

import eyehand.vision as vision


def test_all_names_exist():
    assert sorted(vision.__all__) == sorted(set(vision.__all__))
    for name in vision.__all__:
        assert hasattr(vision, name), name
    for name in ("PinholeCamera", "render_plane", "wall_to_image_homography", "load_image", "ImageError"):
        assert name in vision.__all__


def test_import_does_not_pull_in_scipy_or_skimage():
    # Process-pool workers and the CLI import eyehand.vision; SciPy/scikit-image cost ~1 s.
    code = "import sys, eyehand.vision; print(sorted(m for m in ('scipy', 'skimage') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
