"""Regenerate the wall photos bundled in src/eyehand/inspect/samples/ and the README image
docs/images/sample_annotated.jpg (the tilted wall as `inspect run` annotates it).

    python tools/make_samples.py

Three seeded synthetic photos: a light-grout wall, a tilted dark-grout wall, and a close-up
of one cracked tile (no grout grid, so ``--layout auto`` inspects it as a single tile).
"""

from pathlib import Path

import cv2
import numpy as np

from eyehand.datasets.synthetic import generate_wall
from eyehand.inspect import inspect_image
from eyehand.inspect.report import annotate

OUT = Path(__file__).resolve().parents[1] / "src" / "eyehand" / "inspect" / "samples"


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    light = generate_wall(101, image_size=(1024, 768), cols_visible=(5, 5), tile_mm=(150, 150), aspects=(1.0,),
                          crack_probability=0.3, dark_grout_probability=0.0, textures=("speckled",), tilt_deg=(8, 8))
    dark = generate_wall(202, image_size=(1024, 768), cols_visible=(7, 7), aspects=(1.5,), crack_probability=0.2,
                         dark_grout_probability=1.0, textures=("marble",), tilt_deg=(20, 20))
    (OUT / "wall_light_grout.jpg").write_bytes(light.jpeg_bytes)
    (OUT / "wall_dark_grout_tilted.jpg").write_bytes(dark.jpeg_bytes)
    # A close-up: the first cracked fully visible tile of another wall, rectified.
    wall = generate_wall(303, image_size=(1600, 1200), cols_visible=(3, 3), aspects=(1.0,), crack_probability=1.0,
                         tilt_deg=(0, 5), textures=("plain",), crack_width_px=(3, 6))
    tile = next(t for t in wall.tiles if t.cracked and t.fully_visible)
    size = 480
    dst = np.float32([[0, 0], [size - 1, 0], [size - 1, size - 1], [0, size - 1]])
    M = cv2.getPerspectiveTransform(tile.corners.astype(np.float32), dst)
    crop = cv2.warpPerspective(wall.image, M, (size, size))
    cv2.imwrite(str(OUT / "tile_closeup.jpg"), crop, [cv2.IMWRITE_JPEG_QUALITY, 90])
    for p in sorted(OUT.glob("*.jpg")):
        print(p, p.stat().st_size // 1024, "KiB")
    result = inspect_image(dark.image)
    readme_image = OUT.parents[3] / "docs" / "images" / "sample_annotated.jpg"
    readme_image.parent.mkdir(parents=True, exist_ok=True)
    small = cv2.resize(annotate(dark.image, result), (800, 600), interpolation=cv2.INTER_AREA)
    cv2.imwrite(str(readme_image), small, [cv2.IMWRITE_JPEG_QUALITY, 85])
    print(readme_image)


if __name__ == "__main__":
    main()
