"""The array type names of the package, stated once: every module imports these instead of spelling
``NDArray[np.float64]`` again."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["V3", "Mat", "Vec"]

#: a float64 array of any shape (a vector, a block of samples, a packed layout)
Vec = NDArray[np.float64]
#: the same type where the reader should see a matrix
Mat = Vec
#: three floats passed as a tuple (kernels' scalar interface)
V3 = tuple[float, float, float]
