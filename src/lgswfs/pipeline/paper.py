"""Numbers the paper reports that the pipeline sets its own results beside (not inputs of any
model): they appear in datasets as ``paper_*`` variables and in the claims table."""

from __future__ import annotations

TABLE_2 = {"shack_hartmann": (0.81, 0.24), "pyramid": (0.70, 0.50)}
"""Paper Table 2: normalised average signal variance (RON, photon noise) of 6 LGS combined by
GLS over that of a non-elongated 1″ spot, 40 m, per sensor."""
