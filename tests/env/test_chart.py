"""Land mask from a chart image by k-means (eq. 1)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from uuvplan.env.chart import landmask_from_chart
from uuvplan.errors import DataFormatError

BOUNDS = (0.0, 0.0, 10_000.0, 10_000.0)
WATER_RGB = (170, 210, 245)
LAND_RGB = (235, 220, 170)


def synthetic_land(h: int = 120, w: int = 150) -> np.ndarray:
    """Truth in image orientation (row 0 north): an island and a northern coast."""
    yy, xx = np.mgrid[0:h, 0:w]
    island = (xx - 100) ** 2 + (yy - 80) ** 2 < 20**2
    coast = yy < 25 + 10 * np.sin(xx / 15.0)
    return island | coast


def write_chart(tmp_path: Path, land: np.ndarray, rng: np.random.Generator, noise: float = 12.0,
                fmt: str = "png", colours: tuple = (WATER_RGB, LAND_RGB)) -> Path:
    img = np.where(land[..., None], np.array(colours[1]), np.array(colours[0])).astype(float)
    img += rng.normal(0.0, noise, img.shape)
    path = tmp_path / f"chart.{fmt}"
    Image.fromarray(np.clip(img, 0, 255).astype(np.uint8)).save(path)
    return path


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


@pytest.mark.parametrize("fmt", ["png", "jpeg"])
def test_kmeans_recovers_land_from_noisy_two_colour_chart(tmp_path: Path, fmt: str) -> None:
    land = synthetic_land()
    path = write_chart(tmp_path, land, np.random.default_rng(1), fmt=fmt)
    mask = landmask_from_chart(path, BOUNDS, np.random.default_rng(2))
    assert mask.shape == land.shape and mask.bounds == BOUNDS
    # Mask row 0 is south: flip the image-oriented truth.
    assert iou(~mask.water, land[::-1]) > 0.95
    # The northern coast is at the top of the area (large y).
    assert not mask.is_water(5_000.0, 9_900.0)
    assert mask.is_water(1_000.0, 1_000.0)


def test_resample_and_seed_determinism(tmp_path: Path) -> None:
    land = synthetic_land()
    path = write_chart(tmp_path, land, np.random.default_rng(3))
    a = landmask_from_chart(path, BOUNDS, np.random.default_rng(5), shape=(60, 75))
    b = landmask_from_chart(path, BOUNDS, np.random.default_rng(5), shape=(60, 75))
    assert a.shape == (60, 75)
    np.testing.assert_array_equal(a.water, b.water)


def test_k3_two_water_shades_are_both_water(tmp_path: Path) -> None:
    land = synthetic_land()
    h, w = land.shape
    deep = np.zeros_like(land)
    deep[h // 2 :, : w // 2] = True
    img = np.where(land[..., None], np.array(LAND_RGB), np.array(WATER_RGB)).astype(float)
    img[deep & ~land] = (60, 110, 200)
    img += np.random.default_rng(4).normal(0.0, 6.0, img.shape)
    path = tmp_path / "chart3.png"
    Image.fromarray(np.clip(img, 0, 255).astype(np.uint8)).save(path)
    mask = landmask_from_chart(path, BOUNDS, np.random.default_rng(0), k=3)
    assert iou(~mask.water, land[::-1]) > 0.95


def test_unusable_images_error(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    flat = tmp_path / "flat.png"
    Image.fromarray(np.full((50, 50, 3), 128, np.uint8)).save(flat)
    with pytest.raises(DataFormatError, match="colour"):
        landmask_from_chart(flat, BOUNDS, rng)
    noisy_flat = write_chart(tmp_path, np.zeros((50, 50), bool), rng, noise=3.0)
    with pytest.raises(DataFormatError, match="one colour"):
        landmask_from_chart(noisy_flat, BOUNDS, rng)
    grey = write_chart(tmp_path, synthetic_land(), rng, colours=((90, 90, 90), (200, 200, 200)))
    with pytest.raises(DataFormatError, match="blue"):
        landmask_from_chart(grey, BOUNDS, rng)
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not an image")
    with pytest.raises(DataFormatError, match="readable"):
        landmask_from_chart(junk, BOUNDS, rng)
    with pytest.raises(DataFormatError, match="no such"):
        landmask_from_chart(tmp_path / "missing.png", BOUNDS, rng)
