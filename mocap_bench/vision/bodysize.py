"""How wide the walker is, from her silhouettes (the tracker never reads body size).

The cone model's radii are fixed fractions of the body height (Winter 2009).  People and
renderers differ: clothes, build, a wide torso.  The region error of the PEF (eq. 8)
compares areas, so a model much thinner or wider than the person biases every limb's
fit.  One scale for all radii is estimated at initialization from the trunk: in a side
view the rows between the waist and the chest (55 to 72 % of the height above the soles,
counted from the feet, which segment reliably, rather than from a head that a collar
the colour of the background can cut off) are trunk, the arms hanging inside its
outline.  The median row extent
per frame, then the median over frames: robust to the rows where an arm swings out of
the outline and to those a gap in the silhouette cuts short.
"""

from __future__ import annotations

import numpy as np

from ..body import BodyShape

ROWS = (0.55, 0.72)   # fractions of the height above the soles


def width_scale(sils: list[np.ndarray], heights: list[float]) -> float:
    """Measured trunk width over the model's, from silhouettes and the walker's heights.

    Parameters
    ----------
    sils : 0/1 silhouettes of the walker alone (any crop), one per frame.
    heights : her height in the same pixels, one per frame.

    Returns NaN when no row could be measured.
    """
    ref = BodyShape.from_height(1.0).radii["trunk"]
    model = ref[0] + ref[1]              # trunk width (2 x mean radius) / height
    ratios = []
    for sil, h in zip(sils, heights):
        m = np.asarray(sil) > 0.5
        rows = np.flatnonzero(m.any(axis=1))
        if len(rows) == 0 or h <= 0:
            continue
        y0, y1 = int(rows[-1] - ROWS[1] * h), int(rows[-1] - ROWS[0] * h)
        band = m[y0:y1]
        on = band.any(axis=1)
        if not on.any():
            continue
        # extent, not pixel count: a shirt the colour of the background leaves holes
        cols = np.arange(band.shape[1])
        first = np.where(band, cols, band.shape[1]).min(axis=1)[on]
        last = np.where(band, cols, -1).max(axis=1)[on]
        ratios.append(float(np.median((last - first + 1) / (h * model))))
    return float(np.median(ratios)) if ratios else float("nan")
