"""Numba kernels of the renderer (private; see ``render.py``).

Callers check shapes, dtypes and ranges; the kernels trust their inputs. Images are
float32 (H, W) in DN, ray tables float32 (H, W, 2) of undistorted normalised
coordinates, geometry float64 in the camera frame.

Plane-object geometry rows (discs and patches) share their first 15 columns::

    0:3 centre c, m       3:6 displacement over the exposure v, m
    6:9 in-plane axis e1  9:12 in-plane axis e2   12:15 normal n

followed by, for discs, ``r_in², r_out², half_paper, ink_albedo, paper_albedo`` and,
for patches, ``half_w, half_h, black_albedo, white_albedo``.
"""

# Numba kernels take untyped ndarray/scalar arguments; the callers are typed.
# mypy: disable-error-code="no-untyped-def"
from __future__ import annotations

import math

import numpy as np
from numba import njit

from navlab.vision._camera_kernels import (  # the camera model's kernels, reused here
    distort_one,
)

GEO_COLS = 15
DISC_COLS = 20
PATCH_COLS = 19
BOUNDARY_PER_SIDE = 8


@njit(cache=True, inline="always")
def ray_at(lut, u, v):
    """Bilinearly interpolated ray (x, y) at pixel coordinates (u, v); extrapolates at borders."""
    h, w = lut.shape[0], lut.shape[1]
    iu = math.floor(u)
    iu = min(max(iu, 0), w - 2)
    iv = math.floor(v)
    iv = min(max(iv, 0), h - 2)
    tu = u - iu
    tv = v - iv
    w00 = (1.0 - tu) * (1.0 - tv)
    w01 = tu * (1.0 - tv)
    w10 = (1.0 - tu) * tv
    w11 = tu * tv
    rx = (
        w00 * lut[iv, iu, 0]
        + w01 * lut[iv, iu + 1, 0]
        + w10 * lut[iv + 1, iu, 0]
        + w11 * lut[iv + 1, iu + 1, 0]
    )
    ry = (
        w00 * lut[iv, iu, 1]
        + w01 * lut[iv, iu + 1, 1]
        + w10 * lut[iv + 1, iu, 1]
        + w11 * lut[iv + 1, iu + 1, 1]
    )
    return rx, ry


@njit(cache=True)
def _hash01(ix, iy, seed):
    h = (ix * 374761393 + iy * 668265263 + seed * 1274126177) & 0xFFFFFFFF
    h = ((h ^ (h >> 13)) * 1103515245) & 0xFFFFFFFF
    h = h ^ (h >> 16)
    return h / 4294967296.0


@njit(cache=True)
def _value_noise(x, y, seed):
    fx0 = math.floor(x)
    fy0 = math.floor(y)
    ix = int(fx0)
    iy = int(fy0)
    tx = x - fx0
    ty = y - fy0
    sx = tx * tx * (3.0 - 2.0 * tx)
    sy = ty * ty * (3.0 - 2.0 * ty)
    a = _hash01(ix, iy, seed)
    b = _hash01(ix + 1, iy, seed)
    c = _hash01(ix, iy + 1, seed)
    d = _hash01(ix + 1, iy + 1, seed)
    return (a + (b - a) * sx) * (1.0 - sy) + (c + (d - c) * sx) * sy


@njit(cache=True)
def _floor_albedo_at(x, y, textured, seed, albedo, contrast, feature_m, tile_m, grout_m, grout_alb):
    if not textured:
        return albedo
    if tile_m > 0.0:
        fx = x / tile_m - math.floor(x / tile_m)
        fy = y / tile_m - math.floor(y / tile_m)
        dx = min(fx, 1.0 - fx) * tile_m
        dy = min(fy, 1.0 - fy) * tile_m
        if dx < 0.5 * grout_m or dy < 0.5 * grout_m:
            return grout_alb
    n = (
        0.5 * _value_noise(x / feature_m, y / feature_m, seed)
        + 0.3 * _value_noise(3.0 * x / feature_m, 3.0 * y / feature_m, seed + 1)
        + 0.2 * _value_noise(9.0 * x / feature_m, 9.0 * y / feature_m, seed + 2)
    )
    return albedo + 2.0 * contrast * (n - 0.5)


@njit(cache=True)
def floor_albedo(
    lut,
    rot_wc,
    t_wc,
    textured,
    seed,
    albedo,
    contrast,
    feature_m,
    tile_m,
    grout_m,
    grout_alb,
    wall_alb,
    out,
):
    """Albedo of the floor z = 0 (or ``wall_alb`` off the floor) seen by each pixel, 2×2 samples."""
    h, w = out.shape
    for v in range(h):
        for u in range(w):
            acc = 0.0
            for j in range(2):
                for i in range(2):
                    rx, ry = ray_at(lut, u - 0.25 + 0.5 * i, v - 0.25 + 0.5 * j)
                    dz = rot_wc[2, 0] * rx + rot_wc[2, 1] * ry + rot_wc[2, 2]
                    if dz >= -1e-9 or t_wc[2] <= 0.0:
                        acc += wall_alb
                        continue
                    s = -t_wc[2] / dz
                    dx = rot_wc[0, 0] * rx + rot_wc[0, 1] * ry + rot_wc[0, 2]
                    dy = rot_wc[1, 0] * rx + rot_wc[1, 1] * ry + rot_wc[1, 2]
                    acc += _floor_albedo_at(
                        t_wc[0] + s * dx,
                        t_wc[1] + s * dy,
                        textured,
                        seed,
                        albedo,
                        contrast,
                        feature_m,
                        tile_m,
                        grout_m,
                        grout_alb,
                    )
            out[v, u] = 0.25 * acc


@njit(cache=True)
def tile_extents(lut, tile):
    """Per tile of ``tile`` px: (xmin, xmax, ymin, ymax) of the rays, one pixel of margin."""
    h, w = lut.shape[0], lut.shape[1]
    ty = (h + tile - 1) // tile
    tx = (w + tile - 1) // tile
    ext = np.empty((ty, tx, 4))
    for a in range(ty):
        for b in range(tx):
            v0 = max(a * tile - 1, 0)
            v1 = min((a + 1) * tile + 1, h)
            u0 = max(b * tile - 1, 0)
            u1 = min((b + 1) * tile + 1, w)
            xmin = np.inf
            xmax = -np.inf
            ymin = np.inf
            ymax = -np.inf
            for v in range(v0, v1):
                for u in range(u0, u1):
                    xmin = min(xmin, lut[v, u, 0])
                    xmax = max(xmax, lut[v, u, 0])
                    ymin = min(ymin, lut[v, u, 1])
                    ymax = max(ymax, lut[v, u, 1])
            ext[a, b, 0] = xmin
            ext[a, b, 1] = xmax
            ext[a, b, 2] = ymin
            ext[a, b, 3] = ymax
    return ext


@njit(cache=True)
def plane_boxes(
    geo, half_a, half_b, fx, fy, cx, cy, code, k, r_valid, width, height, tiles, tile, out
):
    """Pixel boxes (x0, y0, x1, y1), end-exclusive and clipped, of planar rectangles.

    The rectangle's boundary at the start, middle and end of the exposure is projected;
    if part of it lies beyond ``r_valid`` the box comes from the ray tiles instead, and
    if it crosses the camera plane the box is the whole image. Empty boxes have
    x1 <= x0.
    """
    n_side = BOUNDARY_PER_SIDE
    for m in range(geo.shape[0]):
        umin = np.inf
        umax = -np.inf
        vmin = np.inf
        vmax = -np.inf
        xmin = np.inf
        xmax = -np.inf
        ymin = np.inf
        ymax = -np.inf
        n_behind = 0
        n_outside = 0
        n_total = 0
        for step in range(3):
            f = 0.5 * step - 0.5
            c0 = geo[m, 0] + f * geo[m, 3]
            c1 = geo[m, 1] + f * geo[m, 4]
            c2 = geo[m, 2] + f * geo[m, 5]
            for side in range(4):
                for q in range(n_side):
                    t = -1.0 + 2.0 * q / n_side
                    if side == 0:
                        a, b = t, -1.0
                    elif side == 1:
                        a, b = 1.0, t
                    elif side == 2:
                        a, b = -t, 1.0
                    else:
                        a, b = -1.0, -t
                    a *= half_a[m]
                    b *= half_b[m]
                    px = c0 + a * geo[m, 6] + b * geo[m, 9]
                    py = c1 + a * geo[m, 7] + b * geo[m, 10]
                    pz = c2 + a * geo[m, 8] + b * geo[m, 11]
                    n_total += 1
                    if pz <= 1e-9:
                        n_behind += 1
                        continue
                    x = px / pz
                    y = py / pz
                    xmin = min(xmin, x)
                    xmax = max(xmax, x)
                    ymin = min(ymin, y)
                    ymax = max(ymax, y)
                    if x * x + y * y >= r_valid * r_valid:
                        n_outside += 1
                        continue
                    xd, yd = distort_one(x, y, code, k)
                    u = fx * xd + cx
                    vv = fy * yd + cy
                    umin = min(umin, u)
                    umax = max(umax, u)
                    vmin = min(vmin, vv)
                    vmax = max(vmax, vv)
        x0, y0, x1, y1 = 0, 0, 0, 0
        if n_behind == n_total:
            pass
        elif n_behind > 0:
            x0, y0, x1, y1 = 0, 0, width, height
        elif n_outside > 0:
            x0, y0, x1, y1 = width, height, 0, 0
            for a_t in range(tiles.shape[0]):
                for b_t in range(tiles.shape[1]):
                    if (
                        tiles[a_t, b_t, 0] <= xmax
                        and tiles[a_t, b_t, 1] >= xmin
                        and tiles[a_t, b_t, 2] <= ymax
                        and tiles[a_t, b_t, 3] >= ymin
                    ):
                        x0 = min(x0, b_t * tile)
                        y0 = min(y0, a_t * tile)
                        x1 = max(x1, (b_t + 1) * tile)
                        y1 = max(y1, (a_t + 1) * tile)
        elif umax < -1e6 or vmax < -1e6 or umin > 1e6 or vmin > 1e6:
            pass
        else:
            x0 = math.floor(umin - 1.0)
            y0 = math.floor(vmin - 1.0)
            x1 = math.ceil(umax + 1.0) + 1
            y1 = math.ceil(vmax + 1.0) + 1
        out[m, 0] = min(max(x0, 0), width)
        out[m, 1] = min(max(y0, 0), height)
        out[m, 2] = min(max(x1, 0), width)
        out[m, 3] = min(max(y1, 0), height)


@njit(cache=True)
def _time_table(geo, m, ss, nt):
    """Plane offsets (n·c, e1·c, e2·c) per (ray sample q, step s), index q·nt + s.

    The exposure is split into ss²·nt equal slots; ray sample q = j·ss + i (sub-pixel
    column i, row j) takes slots rank(q)·nt … rank(q)·nt + nt − 1 with
    rank(q) = q·(ss + 1) mod ss², a permutation that spreads each sub-pixel row and
    column over the whole exposure (like n rooks on a board).
    """
    n_q = ss * ss
    nc = np.empty(n_q * nt)
    e1c = np.empty(n_q * nt)
    e2c = np.empty(n_q * nt)
    for q in range(n_q):
        rank = (q * (ss + 1)) % n_q
        for s in range(nt):
            f = (rank * nt + s + 0.5) / (n_q * nt) - 0.5
            c0 = geo[m, 0] + f * geo[m, 3]
            c1 = geo[m, 1] + f * geo[m, 4]
            c2 = geo[m, 2] + f * geo[m, 5]
            nc[q * nt + s] = geo[m, 12] * c0 + geo[m, 13] * c1 + geo[m, 14] * c2
            e1c[q * nt + s] = geo[m, 6] * c0 + geo[m, 7] * c1 + geo[m, 8] * c2
            e2c[q * nt + s] = geo[m, 9] * c0 + geo[m, 10] * c1 + geo[m, 11] * c2
    return nc, e1c, e2c


@njit(cache=True)
def _plane_hit(rx, ry, nx, ny, nz, nc, e1x, e1y, e1z, e1c, e2x, e2y, e2z, e2c):
    """In-plane coordinates (ok, a, b) where the ray (rx, ry, 1) meets the plane."""
    dn = nx * rx + ny * ry + nz
    if abs(dn) < 1e-12:
        return False, 0.0, 0.0
    t = nc / dn
    if t <= 0.0:
        return False, 0.0, 0.0
    a = t * (e1x * rx + e1y * ry + e1z) - e1c
    b = t * (e2x * rx + e2y * ry + e2z) - e2c
    return True, a, b


@njit(cache=True)
def _disc_class(a, b, rin2, rout2, hp):
    """0 off the paper, 1 ink (the ring), 2 paper (inner disc and margin)."""
    if abs(a) > hp or abs(b) > hp:
        return 0
    r2 = a * a + b * b
    if rin2 <= r2 < rout2:
        return 1
    return 2


@njit(cache=True)
def _lut_x(lut, yy, xx, comp):
    w = lut.shape[1]
    if xx < 0:
        return 2.0 * lut[yy, 0, comp] - lut[yy, 1, comp]
    if xx >= w:
        return 2.0 * lut[yy, w - 1, comp] - lut[yy, w - 2, comp]
    return lut[yy, xx, comp]


@njit(cache=True)
def _lut_ext(lut, yy, xx, comp):
    """Ray table entry, linearly extrapolated one cell past the image border."""
    h = lut.shape[0]
    if yy < 0:
        return 2.0 * _lut_x(lut, 0, xx, comp) - _lut_x(lut, 1, xx, comp)
    if yy >= h:
        return 2.0 * _lut_x(lut, h - 1, xx, comp) - _lut_x(lut, h - 2, xx, comp)
    return _lut_x(lut, yy, xx, comp)


@njit(cache=True)
def _subpixel_weights(ss):
    """Per sub-pixel column (or row) i: left cell (0 or 1 of the 3×3 block) and weight."""
    cell = np.empty(ss, dtype=np.int64)
    wt = np.empty(ss)
    for i in range(ss):
        d = (i + 0.5) / ss - 0.5
        if d < 0.0:
            cell[i] = 0
            wt[i] = d + 1.0
        else:
            cell[i] = 1
            wt[i] = d
    return cell, wt


@njit(cache=True)
def _subpixel_rays(lut, x, y, cell, wt, rows, rays):
    """Rays of the ss × ss sub-pixel samples of pixel (x, y), bilinear in the ray table.

    Sample (i, j) sits at (x − 0.5 + (i + 0.5)/ss, y − 0.5 + (j + 0.5)/ss); the result
    equals :func:`ray_at` there, computed from the pixel's 3 × 3 neighbourhood.
    """
    ss = cell.shape[0]
    inside = 1 <= x < lut.shape[1] - 1 and 1 <= y < lut.shape[0] - 1
    for r in range(3):
        for i in range(ss):
            c0 = x - 1 + cell[i]
            for comp in range(2):
                if inside:
                    a = lut[y - 1 + r, c0, comp]
                    b = lut[y - 1 + r, c0 + 1, comp]
                else:
                    a = _lut_ext(lut, y - 1 + r, c0, comp)
                    b = _lut_ext(lut, y - 1 + r, c0 + 1, comp)
                rows[r, i, comp] = a + wt[i] * (b - a)
    for j in range(ss):
        r0 = cell[j]
        for i in range(ss):
            for comp in range(2):
                a = rows[r0, i, comp]
                rays[j * ss + i, comp] = a + wt[j] * (rows[r0 + 1, i, comp] - a)


@njit(cache=True)
def render_discs(img, gain, lut, boxes, geo, n_time, supersampling, white_dn, black_dn):
    """Paint WhyCon discs (ring, inner disc, paper square) into ``img`` in row order.

    Each pixel averages ``supersampling``² ray samples, each at ``n_time[m]``
    sub-exposure positions (see :func:`_time_table`); samples that miss the paper keep
    the pixel's previous value. A pixel whose footprint on the marker plane (from the
    ray Jacobian, × 1.5, plus the blur travel) lies farther than that from every edge
    (the two circles and the paper square) is uniform and gets its one value without
    sub-sampling: the same result, cheaper.
    """
    ss = supersampling
    height, width = lut.shape[0], lut.shape[1]
    cell, wt = _subpixel_weights(ss)
    rows = np.empty((3, ss, 2))
    rays = np.empty((ss * ss, 2))
    for m in range(geo.shape[0]):
        x0, y0, x1, y1 = boxes[m, 0], boxes[m, 1], boxes[m, 2], boxes[m, 3]
        if x1 <= x0 or y1 <= y0:
            continue
        nt = n_time[m]
        nck, e1c, e2c = _time_table(geo, m, ss, nt)
        e1x, e1y, e1z = geo[m, 6], geo[m, 7], geo[m, 8]
        e2x, e2y, e2z = geo[m, 9], geo[m, 10], geo[m, 11]
        nx, ny, nz = geo[m, 12], geo[m, 13], geo[m, 14]
        rin2, rout2, hp = geo[m, 15], geo[m, 16], geo[m, 17]
        rin, rout = math.sqrt(rin2), math.sqrt(rout2)
        ink_alb, paper_alb = geo[m, 18], geo[m, 19]
        nc0 = nx * geo[m, 0] + ny * geo[m, 1] + nz * geo[m, 2]
        e1c0 = e1x * geo[m, 0] + e1y * geo[m, 1] + e1z * geo[m, 2]
        e2c0 = e2x * geo[m, 0] + e2y * geo[m, 1] + e2z * geo[m, 2]
        v_n = abs(nx * geo[m, 3] + ny * geo[m, 4] + nz * geo[m, 5])
        v_all = math.sqrt(geo[m, 3] ** 2 + geo[m, 4] ** 2 + geo[m, 5] ** 2)
        v_in = math.sqrt(max(v_all * v_all - v_n * v_n, 0.0))
        inv_count = 1.0 / (ss * ss * nt)
        for y in range(y0, y1):
            for x in range(x0, x1):
                g = gain[y, x]
                ink = black_dn + white_dn * ink_alb * g
                paper = black_dn + white_dn * paper_alb * g
                # Fast path: one value for a pixel far from every edge.
                rx = lut[y, x, 0]
                ry = lut[y, x, 1]
                ok0, a0, b0 = _plane_hit(
                    rx, ry, nx, ny, nz, nc0, e1x, e1y, e1z, e1c0, e2x, e2y, e2z, e2c0
                )
                if ok0:
                    if x + 1 < width and y + 1 < height:
                        rxu = 0.5 * (rx + lut[y, x + 1, 0])
                        ryu = 0.5 * (ry + lut[y, x + 1, 1])
                        rxv = 0.5 * (rx + lut[y + 1, x, 0])
                        ryv = 0.5 * (ry + lut[y + 1, x, 1])
                    else:
                        rxu = 0.5 * (rx + _lut_ext(lut, y, x + 1, 0))
                        ryu = 0.5 * (ry + _lut_ext(lut, y, x + 1, 1))
                        rxv = 0.5 * (rx + _lut_ext(lut, y + 1, x, 0))
                        ryv = 0.5 * (ry + _lut_ext(lut, y + 1, x, 1))
                    oku, au, bu = _plane_hit(
                        rxu, ryu, nx, ny, nz, nc0, e1x, e1y, e1z, e1c0, e2x, e2y, e2z, e2c0
                    )
                    okv, av, bv = _plane_hit(
                        rxv, ryv, nx, ny, nz, nc0, e1x, e1y, e1z, e1c0, e2x, e2y, e2z, e2c0
                    )
                    if oku and okv:
                        dn = abs(nx * rx + ny * ry + nz)
                        d2 = rx * rx + ry * ry + 1.0
                        tan_t = math.sqrt(max(d2 - dn * dn, 0.0)) / dn
                        rho = 1.5 * (math.hypot(au - a0, bu - b0) + math.hypot(av - a0, bv - b0))
                        rho += 0.5 * (v_in + v_n * tan_t)
                        r = math.sqrt(a0 * a0 + b0 * b0)
                        edge = min(abs(r - rin), abs(r - rout))
                        edge = min(edge, abs(max(abs(a0), abs(b0)) - hp))
                        if edge > rho:
                            cls = _disc_class(a0, b0, rin2, rout2, hp)
                            if cls == 1:
                                img[y, x] = ink
                            elif cls == 2:
                                img[y, x] = paper
                            continue
                bg = img[y, x]
                acc = 0.0
                _subpixel_rays(lut, x, y, cell, wt, rows, rays)
                for q in range(ss * ss):
                    rx = rays[q, 0]
                    ry = rays[q, 1]
                    dn = nx * rx + ny * ry + nz
                    if abs(dn) < 1e-12:
                        acc += bg * nt
                        continue
                    inv_dn = 1.0 / dn
                    e1d = e1x * rx + e1y * ry + e1z
                    e2d = e2x * rx + e2y * ry + e2z
                    for s in range(q * nt, (q + 1) * nt):
                        t = nck[s] * inv_dn
                        if t <= 0.0:
                            acc += bg
                            continue
                        cls = _disc_class(t * e1d - e1c[s], t * e2d - e2c[s], rin2, rout2, hp)
                        if cls == 0:
                            acc += bg
                        elif cls == 1:
                            acc += ink
                        else:
                            acc += paper
                img[y, x] = acc * inv_count


@njit(cache=True, inline="always")
def _texel(tex, a, b, hw, hh, bilinear):
    """Texture value 0..1 at in-plane (a, b); columns along a, rows against b."""
    th, tw = tex.shape
    tu = (0.5 + 0.5 * a / hw) * tw
    tv = (0.5 - 0.5 * b / hh) * th
    if not bilinear:
        iu = min(max(int(tu), 0), tw - 1)
        iv = min(max(int(tv), 0), th - 1)
        return tex[iv, iu] / 255.0
    fu = tu - 0.5
    fv = tv - 0.5
    iu = min(max(math.floor(fu), 0), tw - 1)
    iv = min(max(math.floor(fv), 0), th - 1)
    ju = min(iu + 1, tw - 1)
    jv = min(iv + 1, th - 1)
    wu = min(max(fu - iu, 0.0), 1.0)
    wv = min(max(fv - iv, 0.0), 1.0)
    top = (1.0 - wu) * tex[iv, iu] + wu * tex[iv, ju]
    bottom = (1.0 - wu) * tex[jv, iu] + wu * tex[jv, ju]
    return ((1.0 - wv) * top + wv * bottom) / 255.0


@njit(cache=True)
def render_patch(img, gain, lut, box, geo, nt, supersampling, white_dn, black_dn, tex, bilinear):
    """Paint one textured rectangle (``geo`` of shape (1, 19)) into ``img`` within ``box``."""
    ss = supersampling
    x0, y0, x1, y1 = box[0], box[1], box[2], box[3]
    if x1 <= x0 or y1 <= y0:
        return
    cell, wt = _subpixel_weights(ss)
    rows = np.empty((3, ss, 2))
    rays = np.empty((ss * ss, 2))
    nck, e1c, e2c = _time_table(geo, 0, ss, nt)
    e1x, e1y, e1z = geo[0, 6], geo[0, 7], geo[0, 8]
    e2x, e2y, e2z = geo[0, 9], geo[0, 10], geo[0, 11]
    nx, ny, nz = geo[0, 12], geo[0, 13], geo[0, 14]
    hw, hh = geo[0, 15], geo[0, 16]
    black_alb, white_alb = geo[0, 17], geo[0, 18]
    inv_count = 1.0 / (ss * ss * nt)
    for y in range(y0, y1):
        for x in range(x0, x1):
            bg = img[y, x]
            g = gain[y, x]
            acc = 0.0
            _subpixel_rays(lut, x, y, cell, wt, rows, rays)
            for q in range(ss * ss):
                rx = rays[q, 0]
                ry = rays[q, 1]
                dn = nx * rx + ny * ry + nz
                if abs(dn) < 1e-12:
                    acc += bg * nt
                    continue
                inv_dn = 1.0 / dn
                e1d = e1x * rx + e1y * ry + e1z
                e2d = e2x * rx + e2y * ry + e2z
                for s in range(q * nt, (q + 1) * nt):
                    t = nck[s] * inv_dn
                    if t <= 0.0:
                        acc += bg
                        continue
                    a = t * e1d - e1c[s]
                    b = t * e2d - e2c[s]
                    if abs(a) > hw or abs(b) > hh:
                        acc += bg
                        continue
                    val = _texel(tex, a, b, hw, hh, bilinear)
                    acc += black_dn + white_dn * (black_alb + (white_alb - black_alb) * val) * g
            img[y, x] = acc * inv_count


@njit(cache=True)
def blend_mask(img, gain, mask, x0, y0, alpha, albedo, white_dn, black_dn):
    """Blend a surface of ``albedo`` into ``img`` with coverage ``alpha`` × mask/255 at (x0, y0)."""
    mh, mw = mask.shape
    for j in range(mh):
        for i in range(mw):
            a = alpha * mask[j, i] / 255.0
            if a <= 0.0:
                continue
            y = y0 + j
            x = x0 + i
            val = black_dn + white_dn * albedo * gain[y, x]
            img[y, x] = img[y, x] * (1.0 - a) + val * a


@njit(cache=True, fastmath={"nnan", "ninf", "nsz"})
def finish(img, bank, index, oy, ox, sign, var0, var_gain, black_dn, out):
    """Add noise, round and clip ``img`` into uint8 ``out``.

    The noise at a pixel of value I is ``sign × bank[index, y + oy, x + ox]`` (unit
    normal × 32) times √(var0 + var_gain · max(I − black_dn, 0)), with the variances
    already divided by 32². Float32 arithmetic throughout.
    """
    h, w = img.shape
    zero = np.float32(0.0)
    half = np.float32(0.5)
    top = np.float32(255.0)
    a = np.float32(var0)
    b = np.float32(var_gain)
    blk = np.float32(black_dn)
    sg = np.float32(sign)
    tmp = np.empty(w, dtype=np.float32)
    for y in range(h):
        row = img[y]
        noise = bank[index, y + oy, ox : ox + w]
        dst = out[y]
        for x in range(w):
            v = row[x]
            sigma = np.sqrt(a + b * max(v - blk, zero))
            tmp[x] = min(max(v + sg * np.float32(noise[x]) * sigma + half, zero), top)
        for x in range(w):
            dst[x] = np.uint8(np.int32(tmp[x]))
