"""Decoding of WhyCode identities: the Manchester-coded ring around the disc (§6.2–6.4)."""

# Numba kernels take untyped ndarray/scalar arguments; the callers are typed.
# mypy: disable-error-code="no-untyped-def"
from __future__ import annotations

import math

import numpy as np
from numba import njit

D_ID = 0  # decoded identity, −1 if none
D_YAW = 1  # rad
D_QUALITY = 2  # fraction of code samples that agree with the decoded half-bits
N_DECODE = 3
MIN_QUALITY = 0.7  # decodes whose samples agree less are dropped


@njit(cache=True, error_model="numpy")
def decode_codes(img, w, h, ells, thresholds, bits, n_samples, radius, lut_id, lut_rot, out):
    """Decode the Manchester-coded WhyCode ring of each ellipse (whycon.md §6.2–6.4).

    ``ells`` rows are (cx, cy, a, b, angle) of outer ellipses in px / rad. The code is
    sampled, bilinearly, at ``n_samples`` (a multiple of 2·bits) equal steps of the
    ellipse parameter θ on the ellipse scaled by ``radius``. Between a fifth and four
    fifths of the samples must be darker than the marker's threshold
    (``thresholds``), which rejects plain rings. The samples are binarised against
    their mean; the half-bit grid is placed by the circular mean of the edge phases;
    each half-bit is read as the mean of its central half; the Manchester pairing is
    the one alignment in which every pair differs; the word (most significant bit
    first, a bit is 0 when its first half is dark) is looked up in ``lut_id`` /
    ``lut_rot``. Yaw = θ of the canonical bit 0 + the ellipse angle. ``out`` rows get
    (id, yaw, quality); id −1 when the ring is not a valid code or fewer than
    ``MIN_QUALITY`` of the samples agree with the decoded half-bits.
    """
    n2 = 2 * bits
    segw = n_samples // n2
    g = np.empty(n_samples)
    cells = np.zeros(n2, dtype=np.bool_)
    two_pi = 2.0 * math.pi
    for k in range(ells.shape[0]):
        out[k, D_ID] = -1.0
        out[k, D_YAW] = math.nan
        out[k, D_QUALITY] = 0.0
        cx = ells[k, 0]
        cy = ells[k, 1]
        a = radius * ells[k, 2]
        b = radius * ells[k, 3]
        ca = math.cos(ells[k, 4])
        sa = math.sin(ells[k, 4])
        inside = True
        total = 0.0
        for j in range(n_samples):
            t = two_pi * j / n_samples
            ct = math.cos(t)
            s_t = math.sin(t)
            u = cx + a * ct * ca - b * s_t * sa
            v = cy + a * ct * sa + b * s_t * ca
            if not (0.0 <= u <= w - 1 and 0.0 <= v <= h - 1):
                inside = False
                break
            xi = np.int64(math.floor(u))
            yi = np.int64(math.floor(v))
            fx = u - xi
            fy = v - yi
            xj = xi + 1 if fx > 0.0 else xi
            yj = yi + 1 if fy > 0.0 else yi
            p00 = float(img[yi * w + xi])
            p01 = float(img[yi * w + xj])
            p10 = float(img[yj * w + xi])
            p11 = float(img[yj * w + xj])
            top = p00 + fx * (p01 - p00)
            g[j] = top + fy * (p10 + fx * (p11 - p10) - top)
            total += g[j]
        if not inside:
            continue
        mean = total / n_samples
        n_dark = 0
        n_below = 0
        for j in range(n_samples):
            if g[j] < mean:
                n_dark += 1
            if g[j] < thresholds[k]:
                n_below += 1
        if n_dark < n_samples // 4 or n_dark > n_samples - n_samples // 4:
            continue
        if n_below < n_samples // 5 or n_below > n_samples - n_samples // 5:
            continue  # not a two-tone ring at the marker's own threshold (a plain ring)
        sum_c = 0.0
        sum_s = 0.0
        n_edges = 0
        for j in range(n_samples):
            jm = j - 1 if j > 0 else n_samples - 1
            if (g[j] < mean) != (g[jm] < mean):
                phase = two_pi * (j - 0.5) / segw
                sum_c += math.cos(phase)
                sum_s += math.sin(phase)
                n_edges += 1
        if n_edges < bits:
            continue
        off = math.atan2(sum_s, sum_c) * segw / two_pi
        for m in range(n2):
            j0 = np.int64(math.ceil(off + (m + 0.25) * segw))
            j1 = np.int64(math.floor(off + (m + 0.75) * segw))
            acc = 0.0
            cnt = 0
            for j in range(j0, j1 + 1):
                acc += g[j % n_samples]
                cnt += 1
            cells[m] = acc / max(cnt, 1) < mean
        align = -1
        for a0 in range(2):
            ok = True
            for i in range(bits):
                if cells[(2 * i + a0) % n2] == cells[(2 * i + 1 + a0) % n2]:
                    ok = False
                    break
            if ok:
                if align >= 0:
                    align = -2  # both alignments fit: a periodic word
                    break
                align = a0
        if align < 0:
            continue
        word = 0
        for i in range(bits):
            word = word * 2 + (0 if cells[(2 * i + align) % n2] else 1)
        ident = lut_id[word]
        if ident < 0:
            continue
        agree = 0
        for j in range(n_samples):
            cell = np.int64(math.floor((j - off) / segw)) % n2
            if (g[j] < mean) == cells[cell]:
                agree += 1
        quality = agree / n_samples
        out[k, D_QUALITY] = quality
        if quality < MIN_QUALITY:
            continue
        theta0 = two_pi * (off + align * segw) / n_samples
        yaw = theta0 - lut_rot[word] * two_pi / bits + ells[k, 4]
        out[k, D_ID] = ident
        out[k, D_YAW] = math.atan2(math.sin(yaw), math.cos(yaw))
