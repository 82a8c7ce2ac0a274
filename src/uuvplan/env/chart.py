"""Land mask from a chart image by k-means colour clustering (paper eq. 1).

The paper separates the water-covered zone from the coast by clustering the
pixels of a map image into ``k`` groups minimising the squared error (eq. 1).
:func:`landmask_from_chart` does the same with
:func:`scipy.cluster.vq.kmeans2` (k-means++ initialisation, seeded by the
caller's generator) on the RGB colours, then decides which clusters are
water.

Water rule (documented, deterministic):

* the *blueness* of a cluster is ``B - max(R, G)`` of its mean colour
  (RGB in [0, 1]); water on maps and charts is blue or blue-grey, land is
  buff, yellow, green, grey or white-ish with no blue excess;
* the bluest cluster is water; a cluster whose blueness is within 0.02 of it
  ties, and the tie goes to the larger cluster;
* with ``k = 2`` the other cluster is land;
* with ``k > 2`` every other cluster that is itself noticeably blue
  (blueness >= 0.02, about 5 levels of 255) is water as well, so several
  shades of blue (deep and shallow water) all count as water, while buff,
  yellow, green, grey and white clusters (land, labels, roads) are land.

The image is unusable (:class:`~uuvplan.errors.DataFormatError`) when it
cannot be read, is essentially one colour (cluster centres within 0.1 RGB of
each other), or has no blue cluster (blueness of the bluest below 0.02).

Image row 0 is the northern edge; the mask's row 0 is the southern edge, so
rows are flipped.  The result is resampled (nearest neighbour) to ``shape``.
Large images are clustered on a random sample of 200 000 pixels (drawn with
the caller's generator); every pixel is then labelled by its nearest centre.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from uuvplan.env.landmask import LandMask
from uuvplan.errors import DataFormatError, ScenarioError

log = logging.getLogger(__name__)

#: Pixels used to fit the clusters (all pixels are labelled afterwards).
MAX_FIT_PIXELS = 200_000
#: Minimum blue excess B - max(R, G) of the water cluster (RGB in [0, 1]).
MIN_BLUENESS = 0.02
#: Minimum RGB distance between cluster centres for a usable two-colour image.
MIN_CONTRAST = 0.1
#: Largest chart image [pixels] (its RGB copy takes 24 bytes a pixel: 600 MB at the limit).
MAX_PIXELS = 25_000_000
#: Smallest share of water pixels for a usable chart (stations and obstacles need water).
MIN_WATER_FRACTION = 0.01


def _read_rgb(path: Path) -> NDArray[np.float64]:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as img:
            # The header's size is checked before decoding: a small file may claim 40000 x 40000.
            w, h = img.size
            if w * h > MAX_PIXELS:
                raise DataFormatError(f"{path}: chart image of {w} x {h} pixels is too large "
                                      f"(at most {MAX_PIXELS:,} pixels); scale it down")
            if img.format not in ("PNG", "JPEG"):
                raise DataFormatError(f"{path}: a {img.format} image; the chart must be a PNG or JPEG")
            rgb = np.asarray(img.convert("RGB"), dtype=float) / 255.0
    except FileNotFoundError as exc:
        raise DataFormatError(f"{path}: no such chart image") from exc
    except Image.DecompressionBombError as exc:  # PIL's own guard, at open, for huge headers
        raise DataFormatError(f"{path}: chart image is too large (at most {MAX_PIXELS:,} pixels); "
                              "scale it down") from exc
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError) as exc:
        # PIL raises SyntaxError for some corrupt PNG chunks, OSError for truncated data.
        raise DataFormatError(f"{path}: not a readable PNG/JPEG chart image") from exc
    if rgb.ndim != 3 or min(rgb.shape[:2]) < 2:
        raise DataFormatError(f"{path}: chart image must be at least 2 x 2 pixels")
    return rgb


def water_clusters(centres: NDArray[np.float64], counts: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Which cluster centres (``(k, 3)`` RGB in [0, 1]) are water (see module docs)."""
    blue = centres[:, 2] - np.maximum(centres[:, 0], centres[:, 1])
    best = float(blue.max())
    if best < MIN_BLUENESS:
        raise DataFormatError(
            f"chart has no blue water cluster (best blue excess {best:.3f} < {MIN_BLUENESS}); "
            "use a colour chart with blue water"
        )
    tied = np.flatnonzero(blue >= best - 0.02)
    w = int(tied[np.argmax(counts[tied])])
    water = np.zeros(len(centres), dtype=bool)
    water[w] = True
    if len(centres) > 2:
        water |= blue >= MIN_BLUENESS
    return water


def landmask_from_chart(
    path: str | Path,
    bounds: Sequence[float],
    rng: np.random.Generator,
    shape: tuple[int, int] | None = None,
    k: int = 2,
) -> LandMask:
    """Land mask from a chart image by k-means colour clustering (eq. 1).

    Parameters
    ----------
    path : str or Path
        PNG or JPEG image; row 0 is north, column 0 is west.
    bounds : sequence of float
        ``(xmin, ymin, xmax, ymax)`` [m] the image covers in the local frame.
    rng : numpy.random.Generator
        Seeds the k-means++ initialisation and the pixel sample.
    shape : tuple of int, optional
        Raster shape ``(ny, nx)`` of the result; default: the image size.
    k : int
        Number of colour clusters (>= 2); see the module docstring for which
        clusters count as water.

    Returns
    -------
    LandMask
        South-origin raster over ``bounds``.

    Raises
    ------
    DataFormatError
        Unreadable image, essentially a single colour, or no blue cluster.
    """
    from scipy.cluster.vq import kmeans2, vq

    path = Path(path)
    k = int(k)
    if k < 2:
        raise ScenarioError(f"chart k (number of colour clusters) must be >= 2, got {k}")
    if len(bounds) != 4:
        raise ScenarioError(f"chart bounds must be (xmin, ymin, xmax, ymax) metres, got {bounds}")
    rgb = _read_rgb(path)
    h, w, _ = rgb.shape
    pixels = rgb.reshape(-1, 3)
    fit = pixels
    if len(pixels) > MAX_FIT_PIXELS:
        fit = pixels[rng.choice(len(pixels), MAX_FIT_PIXELS, replace=False)]
    if len(np.unique(fit, axis=0)) < k:
        raise DataFormatError(f"{path}: chart has fewer than k={k} distinct colours")
    centres, _ = kmeans2(fit, k, iter=30, minit="++", missing="raise", rng=rng)
    spread = np.linalg.norm(centres[:, None, :] - centres[None, :, :], axis=-1).max()
    if spread < MIN_CONTRAST:
        raise DataFormatError(
            f"{path}: chart is essentially one colour (cluster spread {spread:.3f}); "
            "cannot separate water from land"
        )
    labels, _ = vq(pixels, centres)
    counts = np.bincount(labels, minlength=k)
    is_water = water_clusters(centres, counts)
    log.debug("chart %s: centres %s, water clusters %s", path, centres.round(3), is_water)
    water = is_water[labels].reshape(h, w)[::-1]  # image row 0 is north
    if water.mean() < MIN_WATER_FRACTION:
        raise DataFormatError(f"{path}: only {100 * water.mean():.2g} % of the chart is water "
                              f"(at least {100 * MIN_WATER_FRACTION:g} %); use a chart of a sea area")
    mask = LandMask(water, tuple(bounds))  # type: ignore[arg-type]
    if shape is not None and tuple(shape) != (h, w):
        mask = mask.resample(shape)
    return mask
