"""WhyCode identities: necklace code words, decoding of the code ring, marker textures.

A WhyCode marker is a WhyCon marker whose white centre carries ``n`` Manchester-coded
bits (whycon.md §2, §6): a black disc of radius R, a white disc of radius 0.6·R, n black
"teeth" between radii 0.343·R and 0.6·R, one per angular slot of 2π/n, and a white
centre disc of radius 0.343·R. A tooth fills the first half of its slot for bit 0 and
the second half for bit 1, so every word is half black and the detector's area ratio
does not depend on the id.

Angles follow the image convention: measured from the marker's x axis (the texture's
+column direction) toward its y axis (the texture's +row direction), i.e. clockwise
as seen on screen. Bit i (the i-th most significant bit of the code word) occupies
angles [2πi/n, 2π(i + 1)/n).

Rotating a marker rotates its word, so an identity is a rotation class of n-bit words
(a necklace). Periodic words are dropped (their rotation is ambiguous); the id is the
index of a class in increasing order of its smallest rotation, its *canonical word*,
counted from 0 (WhyCode's tools number from 1). With a minimum Hamming distance
h > 1 classes are accepted greedily in that order only if every rotation differs
from every accepted class in at least h bits.

The layout, the reading order (most significant bit first, in the direction of
increasing angle) and the enumeration follow whycon.md §2 and §6; the counts equal
whycode-gen's. Whether markers printed by whycode-gen read in the same angular
direction has not been checked on a print: a marker laid out in the opposite
direction would decode to the class of its reversed word.

References
----------
.. [1] Lightbody, Krajník, Hanheide, "A versatile high-performance visual fiducial
   marker detection system with scalable identity encoding", ACM SAC 2017.
.. [2] Ulrich et al., "Towards fast fiducial marker with full 6 DOF pose estimation",
   ACM SAC 2022 (edge-phase alignment; ``shared/reference/whycon.md`` §6).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from navlab.vision import _whycon_kernels as _k
from navlab.vision.errors import VisionInputError

if TYPE_CHECKING:
    from navlab.vision.detection import MarkerDetection

__all__ = [
    "PRINT_MARGIN_M",
    "WHYCODE_AREA_RATIO",
    "WHYCODE_RATIO",
    "NecklaceCode",
    "decode_identities",
    "necklace_code",
    "whycode_texture",
]

PRINT_MARGIN_M = 0.015  # white paper ``navlab markers make`` prints around a ring, m
WHYCODE_RATIO = 33.0 / 70.0
"""Nominal inner/outer diameter ratio of a WhyCode marker, and the radius (in outer radii)
at which its code ring is sampled (the middle of the code annulus, 330/700)."""

WHYCODE_AREA_RATIO = math.sqrt(
    (240.0 / 700.0) ** 2 + 0.5 * ((420.0 / 700.0) ** 2 - (240.0 / 700.0) ** 2)
)
"""Diameter ratio of a disc with the white area of a WhyCode marker (≈ 0.489): the centre
disc plus half the code annulus, whatever the id (Manchester code)."""

CODE_INNER = 240.0 / 700.0
"""Inner radius of the code annulus, in outer radii."""

CODE_OUTER = 420.0 / 700.0
"""Outer radius of the code annulus (radius of the white disc), in outer radii."""

MAX_BITS = 16


@dataclass(frozen=True, slots=True, eq=False)
class NecklaceCode:
    """The identities of n-bit WhyCode markers and a lookup table for decoding.

    Attributes
    ----------
    bits : int
        Bits per marker, n.
    min_hamming : int
        Minimum Hamming distance between classes, h.
    words : tuple of int
        Canonical (smallest-rotation) word of each id; ``words[id]``.
    lut_id : ndarray of shape (2**bits,), int32
        Id of every n-bit word, −1 for words outside the code.
    lut_rot : ndarray of shape (2**bits,), int32
        For a code word, the rotation m such that the word is the canonical word
        rotated left by m bits (its most significant bit is the canonical bit m).
    """

    bits: int
    min_hamming: int
    words: tuple[int, ...]
    lut_id: NDArray[np.int32]
    lut_rot: NDArray[np.int32]

    @property
    def count(self) -> int:
        """Number of identities."""
        return len(self.words)


def _rotl(words: NDArray[np.int64], m: int, bits: int) -> NDArray[np.int64]:
    mask = (1 << bits) - 1
    return ((words << m) | (words >> (bits - m))) & mask if m else words.copy()


def _popcount(values: NDArray[np.int64]) -> NDArray[np.int64]:
    v = values.copy()
    count = np.zeros_like(v)
    while np.any(v):
        count += v & 1
        v >>= 1
    return count


def necklace_code(bits: int, *, min_hamming: int = 1) -> NecklaceCode:
    """The WhyCode identities of ``bits``-bit markers.

    Parameters
    ----------
    bits : int
        Bits per marker, 2..16.
    min_hamming : int
        Minimum Hamming distance between any two classes (over all rotations), ≥ 1.

    Returns
    -------
    NecklaceCode
        Canonical words in id order and the decoding tables, arrays of shape
        (2**bits,) indexed by word. For h = 1 the count is
        the number of aperiodic necklaces (Lyndon words): 3, 9, 30, 99, 335 ids for
        4, 6, 8, 10, 12 bits (whycon.md §6.1).

    Raises
    ------
    VisionInputError
        If ``bits`` or ``min_hamming`` is out of range.
    """
    if isinstance(bits, bool) or not isinstance(bits, int) or not 2 <= bits <= MAX_BITS:
        raise VisionInputError(f"bits must be an integer in 2..{MAX_BITS}, got {bits!r}")
    if isinstance(min_hamming, bool) or not isinstance(min_hamming, int) or min_hamming < 1:
        raise VisionInputError(f"min_hamming must be an integer >= 1, got {min_hamming!r}")
    words = np.arange(1 << bits, dtype=np.int64)
    rotations = np.stack([_rotl(words, m, bits) for m in range(bits)])
    canonical = rotations.min(axis=0)
    periodic = np.any(rotations[1:] == words[None, :], axis=0)
    candidates = np.unique(canonical[(canonical == words) & ~periodic])
    accepted: list[int] = []
    acc_rot = np.zeros((0, bits), dtype=np.int64)  # every rotation of every accepted class
    for c in candidates.tolist():
        if min_hamming > 1 and accepted:
            dist = _popcount(acc_rot ^ np.int64(c))
            if int(dist.min()) < min_hamming:
                continue
        accepted.append(int(c))
        rots = np.array([int(_rotl(np.array([c]), m, bits)[0]) for m in range(bits)])
        acc_rot = np.vstack((acc_rot, rots[None, :]))
    lut_id = np.full(1 << bits, -1, dtype=np.int32)
    lut_rot = np.zeros(1 << bits, dtype=np.int32)
    for ident, rots in enumerate(acc_rot):
        lut_id[rots] = ident
        lut_rot[rots] = np.arange(bits, dtype=np.int32)
    lut_id.setflags(write=False)
    lut_rot.setflags(write=False)
    return NecklaceCode(bits, min_hamming, tuple(accepted), lut_id, lut_rot)


def whycode_texture(
    marker_id: int,
    bits: int,
    size_px: int,
    *,
    min_hamming: int = 1,
    paper_scale: float = 1.25,
    supersampling: int = 4,
) -> NDArray[np.uint8]:
    """Draw a WhyCode marker as a grey texture (for :class:`~navlab.sim.scene.TexturedPatch`).

    Parameters
    ----------
    marker_id : int
        Identity, ``0 <= marker_id < necklace_code(bits).count``.
    bits : int
        Bits of the code, 2..16.
    size_px : int
        Side of the square texture, px (the white paper); ≥ 16.
    min_hamming : int
        Minimum Hamming distance of the code the id belongs to.
    paper_scale : float
        Side of the paper over the outer diameter of the black disc, ≥ 1 (1.25, as
        :class:`~navlab.sim.scene.DiscMarker`). A patch of side
        ``paper_scale × outer_m`` then shows a marker of diameter ``outer_m``.
    supersampling : int
        Samples per texel side for anti-aliasing, 1..16.

    Returns
    -------
    ndarray of shape (size_px, size_px), uint8
        0 for ink, 255 for paper, anti-aliased; the marker's x axis runs along the
        columns, bit 0 starts at angle 0 (see the module notes).

    Raises
    ------
    VisionInputError
        If a parameter is out of range (named in the message).
    """
    code = necklace_code(bits, min_hamming=min_hamming)
    if isinstance(marker_id, bool) or not isinstance(marker_id, int):
        raise VisionInputError(f"marker_id must be an integer, got {marker_id!r}")
    if not 0 <= marker_id < code.count:
        raise VisionInputError(
            f"marker_id must be in 0..{code.count - 1} for {bits} bits "
            f"(min_hamming {min_hamming}), got {marker_id}"
        )
    if isinstance(size_px, bool) or not isinstance(size_px, int) or size_px < 16:
        raise VisionInputError(f"size_px must be an integer >= 16, got {size_px!r}")
    if not (math.isfinite(paper_scale) and paper_scale >= 1.0):
        raise VisionInputError(f"paper_scale must be finite and >= 1, got {paper_scale}")
    if not 1 <= supersampling <= 16:
        raise VisionInputError(f"supersampling must be in 1..16, got {supersampling}")
    word = code.words[marker_id]
    bit_values = np.array([(word >> (bits - 1 - i)) & 1 for i in range(bits)], dtype=bool)
    centre = size_px / 2.0
    radius = size_px / (2.0 * paper_scale)
    grid = np.arange(size_px, dtype=np.float64)
    ink = np.zeros((size_px, size_px))
    for sy in range(supersampling):
        dy = (grid[:, None] + (sy + 0.5) / supersampling - centre) / radius
        for sx in range(supersampling):
            dx = (grid[None, :] + (sx + 0.5) / supersampling - centre) / radius
            r = np.hypot(dx, dy)
            turns = np.mod(np.arctan2(dy, dx), 2.0 * np.pi) * bits / (2.0 * np.pi)
            slot = np.minimum(turns.astype(np.int64), bits - 1)
            second_half = (turns - slot) >= 0.5
            tooth = bit_values[slot] == second_half  # bit 0: first half black
            black = ((r >= CODE_OUTER) & (r < 1.0)) | ((r >= CODE_INNER) & (r < CODE_OUTER) & tooth)
            ink += black
    ink /= supersampling * supersampling
    return np.asarray(np.rint(255.0 * (1.0 - ink)), dtype=np.uint8)


def decode_rows(
    gray: NDArray[np.uint8],
    ellipses: NDArray[np.float64],
    thresholds: NDArray[np.float64],
    code: NecklaceCode,
    samples: int,
) -> NDArray[np.float64]:
    """Decode the code rings of several outer ellipses (checked inputs; used by the detector).

    Parameters
    ----------
    gray : ndarray of shape (H, W), uint8, C-contiguous
        The frame.
    ellipses : ndarray of shape (K, 5)
        (cx, cy, a, b, angle) of each outer ellipse, px and rad.
    thresholds : ndarray of shape (K,)
        Grey threshold of each marker, DN.
    code : NecklaceCode
        The identities.
    samples : int
        Samples around the code ring (rounded up to a multiple of 2·bits).

    Returns
    -------
    ndarray of shape (K, 3)
        id (−1 if none), yaw (rad, NaN if none) and quality (fraction of samples that
        agree with the decoded half-bits) of each ellipse.
    """
    n2 = 2 * code.bits
    n_samples = n2 * max(4, -(-samples // n2))
    out = np.empty((len(ellipses), _k.N_DECODE))
    if len(ellipses):
        h, w = gray.shape
        _k.decode_codes(
            gray.reshape(-1),
            w,
            h,
            np.ascontiguousarray(ellipses, dtype=np.float64),
            np.ascontiguousarray(thresholds, dtype=np.float64),
            code.bits,
            n_samples,
            WHYCODE_RATIO,
            code.lut_id,
            code.lut_rot,
            out,
        )
    return out


def decode_identities(
    image: NDArray[np.uint8],
    detections: Sequence[MarkerDetection],
    *,
    bits: int,
    min_hamming: int = 1,
    samples: int = 360,
) -> tuple[tuple[int | None, float | None], ...]:
    """Decode the WhyCode identity and yaw of detected markers.

    The code ring is sampled on the outer ellipse scaled by :data:`WHYCODE_RATIO`,
    ``samples`` points evenly spaced in the ellipse parameter θ (whycon.md §6.2–6.4).

    Parameters
    ----------
    image : ndarray of shape (H, W), uint8
        The grey frame the markers were detected in.
    detections : sequence of MarkerDetection
        Markers found in ``image``.
    bits : int
        Bits of the code, 2..16.
    min_hamming : int
        Minimum Hamming distance of the code.
    samples : int
        Samples around the code ring, ≥ 4·bits (rounded up to a multiple of 2·bits).

    Returns
    -------
    tuple of (int or None, float or None)
        Per detection, the id and the yaw, rad in (−π, π]: the image direction of the
        marker's x axis, from +u toward +v. (None, None) where the ring is no valid
        code (a plain WhyCon marker, too small, blurred or partly outside the image).

    Raises
    ------
    VisionInputError
        If ``image`` is not a 2-D uint8 array or an option is out of range.
    """
    arr = np.asarray(image)
    if arr.dtype != np.uint8 or arr.ndim != 2:
        raise VisionInputError(f"image must be a 2-D uint8 array, got {arr.dtype} {arr.shape}")
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 4 * bits:
        raise VisionInputError(f"samples must be an integer >= 4·bits, got {samples!r}")
    code = necklace_code(bits, min_hamming=min_hamming)
    ells = np.array(
        [(*d.center_px, *d.axes_px, d.angle_rad) for d in detections], dtype=np.float64
    ).reshape(-1, 5)
    thr = np.array([float(d.threshold) for d in detections], dtype=np.float64)
    rows = decode_rows(np.ascontiguousarray(arr), ells, thr, code, samples)
    return tuple(
        (int(row[_k.D_ID]), float(row[_k.D_YAW])) if row[_k.D_ID] >= 0 else (None, None)
        for row in rows
    )
