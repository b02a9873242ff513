"""The composite's PNG keeps an 8-bit photo's own pixels (docs/compositing.md, "Exposure")."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from PIL import Image

from envpaint.composite.output import encode_composite
from envpaint.composite.plate import load_plate


def test_every_8_bit_code_survives_decode_float32_and_encode(tmp_path):
    # every sRGB code in every channel, as a photo: 256 x 64 pixels, the channels shuffled
    codes = np.arange(256, dtype=np.uint8)
    rng = np.random.default_rng(0)
    photo = np.stack([np.stack([rng.permutation(codes) for _ in range(3)], -1)
                      for _ in range(64)])
    for suffix, fmt in ((".png", "PNG"), (".jpg", "JPEG")):
        path = tmp_path / f"photo{suffix}"
        Image.fromarray(photo).save(path, format=fmt, quality=95)
        with Image.open(path) as im:
            original = np.asarray(im.convert("RGB"))  # a JPEG's decoded codes are its pixels
        plate = load_plate(path)
        assert plate.dtype == np.float32
        data = encode_composite(Path("composite.png"), plate)
        assert np.array_equal(np.asarray(Image.open(io.BytesIO(data))), original), suffix
