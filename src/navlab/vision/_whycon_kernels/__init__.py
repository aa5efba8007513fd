"""Numba kernels of the WhyCon detector (private; see ``whycon.py`` and ``whycode.py``).

Callers check shapes, dtypes and ranges; the kernels trust their inputs. The image
is a flat, C-ordered uint8 view of an (H, W) frame, indexed ``p = y·W + x``.

Modules, from the pixels up:

- :mod:`.layout`: column indices of the parameter, result, track and fill-statistics
  vectors, fill flags, counters and test outcomes.
- :mod:`.fill`: lazy classification against a threshold map, with stamped label
  codes, and the run-based flood fill, plus sums over a fill's runs.
- :mod:`.tiles`: the local threshold map of the full search.
- :mod:`.moments`: the ellipse of given second moments.
- :mod:`.blur`: the Gaussian-blurred disc, tabulated.
- :mod:`.profile`: one pass over a marker's pixels (radial and sector profiles,
  grey-level moments) and the fit of the blurred-ring model to its profile.
- :mod:`.measure`: the sub-pixel measurement of a candidate and tests 6 and 7.
- :mod:`.accept`: WhyCon's binary tests (whycon.md §3.4), in order, the
  verification at a candidate's own threshold and the claim of its pixels.
- :mod:`.search`: full search, tracking with coasting, and the per-frame drivers.
- :mod:`.decode`: WhyCode identities from the code ring.

Calls between kernels with array arguments cost reference counting (tens of ns), so
the per-pixel loops (the fill, the profile pass, the code sampling) make no calls.
"""

from navlab.vision._whycon_kernels import layout
from navlab.vision._whycon_kernels.accept import accept, test_candidate, test_ring, verify
from navlab.vision._whycon_kernels.blur import blur_table, disc_profile
from navlab.vision._whycon_kernels.decode import (
    D_ID,
    D_QUALITY,
    D_YAW,
    MIN_QUALITY,
    N_DECODE,
    decode_codes,
)
from navlab.vision._whycon_kernels.fill import (
    begin_frame,
    classify,
    darkest,
    flood_fill,
    grey_sum,
    new_pass,
    relabel,
    scalar_map,
)
from navlab.vision._whycon_kernels.layout import *  # noqa: F403 - the column indices
from navlab.vision._whycon_kernels.measure import measure
from navlab.vision._whycon_kernels.moments import ellipse_from_moments
from navlab.vision._whycon_kernels.profile import fit_profile, sample_marker
from navlab.vision._whycon_kernels.search import (
    detect_frame,
    full_search,
    scan_box,
    search_frame,
    search_region,
    track_one,
    update_tracks,
    van_der_corput,
)
from navlab.vision._whycon_kernels.tiles import local_thresholds
