"""Procedural textures of the simulated building (private).

Every texture is a float32 image, row 0 at the top, whose values are reflectances (about
0.05 for black paint to 0.95 for white paper); emissive parts (lamp panels, window glass)
are above 1 and saturate once lit. Textures meant to repeat (plaster, bricks, tiles) are
periodic in both directions, so they tile without seams. Every function takes a
:class:`numpy.random.Generator`, so the same seed draws the same building.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "brick",
    "cabinet",
    "ceiling",
    "column",
    "cork_board",
    "door",
    "fabric",
    "floor_tiles",
    "linoleum",
    "painted_wall",
    "plant",
    "poster",
    "smooth_noise",
    "stairs_front",
    "stairs_side",
    "terrazzo",
    "whiteboard",
    "window_glass",
    "wood_panels",
]

#: texels per metre of the wall and furniture textures (1 cm)
PX_PER_M = 100


def _px(metres: float, per_m: float = PX_PER_M) -> int:
    return max(4, round(metres * per_m))


def smooth_noise(rng: np.random.Generator, shape: tuple[int, int], scale_px: float) -> np.ndarray:
    """Periodic Gaussian-filtered white noise of unit standard deviation.

    ``scale_px`` is the correlation length in texels; the noise is filtered in the Fourier
    domain, so it wraps around in both directions (the textures tile without seams).
    """
    white = rng.standard_normal(shape)
    ky = np.fft.fftfreq(shape[0])[:, None]
    kx = np.fft.fftfreq(shape[1])[None, :]
    gain = np.exp(-2.0 * (np.pi * scale_px) ** 2 * (kx**2 + ky**2))
    out = np.fft.ifft2(np.fft.fft2(white) * gain).real
    std = out.std()
    return out / std if std > 0 else out


def _grain(rng: np.random.Generator, shape: tuple[int, int], coarse: float, fine: float):
    return coarse * smooth_noise(rng, shape, 12.0) + fine * smooth_noise(rng, shape, 1.0)


def _rect(img: np.ndarray, r0: float, r1: float, c0: float, c1: float, value) -> None:
    """Fill rows [r0, r1) and columns [c0, c1) (fractions of the image size) with value."""
    h, w = img.shape
    a, b = round(r0 * h), round(r1 * h)
    c, d = round(c0 * w), round(c1 * w)
    img[max(0, a) : min(h, b), max(0, c) : min(w, d)] = value


def _text_lines(
    rng: np.random.Generator,
    img: np.ndarray,
    box: tuple[float, float, float, float],
    *,
    ink: float,
    line_px: int = 4,
    gap_px: int = 5,
) -> None:
    """Rows of dashes of random lengths (words) inside ``box`` = (r0, r1, c0, c1) fractions."""
    h, w = img.shape
    r0, r1 = int(box[0] * h), int(box[1] * h)
    c0, c1 = int(box[2] * w), int(box[3] * w)
    r = r0
    while r + line_px <= r1:
        c = c0
        end = c1 - int(rng.integers(0, max(1, (c1 - c0) // 3)))
        while c < end:
            word = int(rng.integers(4, 18))
            img[r : r + line_px, c : min(c + word, end)] = ink
            c += word + int(rng.integers(3, 7))
        r += line_px + gap_px


def plaster(rng: np.random.Generator, size_m=(2.0, 2.0), base=0.7, amp=0.035) -> np.ndarray:
    shape = (_px(size_m[1]), _px(size_m[0]))
    return (base + amp * _grain(rng, shape, 1.0, 0.4)).astype(np.float32)


def painted_wall(
    rng: np.random.Generator,
    height_m: float,
    *,
    width_m: float = 2.0,
    base: float = 0.72,
    dado: tuple[float, float] | None = None,
    rail_m: float | None = None,
    skirting: float = 0.22,
) -> np.ndarray:
    """A plastered, painted wall of the full height: skirting board, optional dado band.

    ``dado = (height_m, reflectance)`` paints the lower band (corridors: a darker, washable
    paint up to about 1 m) with a thin rail on top; ``rail_m`` adds a picture rail.
    """
    shape = (_px(height_m), _px(width_m))
    img = base + 0.03 * _grain(rng, shape, 1.0, 0.5)
    h = shape[0]

    def row(z: float) -> int:  # texture row of height z (row 0 at the top)
        return round((1.0 - z / height_m) * h)

    if dado is not None:
        dz, dval = dado
        img[row(dz) :] = dval + 0.025 * _grain(rng, (h - row(dz), shape[1]), 1.0, 0.6)
        img[row(dz + 0.03) : row(dz)] = min(1.0, dval * 0.6)
    if rail_m is not None:
        img[row(rail_m + 0.02) : row(rail_m)] = base * 0.75
    img[row(0.10) :] = skirting
    return img.astype(np.float32)


def brick(
    rng: np.random.Generator, *, base=0.48, var=0.08, mortar=0.72, n_u=5, n_v=8
) -> np.ndarray:
    """Running-bond bricks 24 × 7.5 cm, ``n_u`` × ``n_v`` per tile (a period of 1.2 × 0.6 m)."""
    bw, bh = 24, 8  # texels per brick (1 cm texels; 7.5 cm bricks rounded)
    shape = (bh * n_v, bw * n_u)
    img = np.empty(shape)
    tones = base + var * rng.standard_normal((n_v, n_u))
    for i in range(n_v):
        shift = (bw // 2) * (i % 2)
        for j in range(n_u):
            cols = (np.arange(j * bw, (j + 1) * bw) + shift) % shape[1]
            img[i * bh : (i + 1) * bh, cols] = tones[i, j]
        img[i * bh, :] = mortar
        for j in range(n_u):
            img[i * bh : (i + 1) * bh, (j * bw + shift) % shape[1]] = mortar
    img += 0.03 * _grain(rng, shape, 0.5, 1.0)
    return img.astype(np.float32)


def tiles(
    rng: np.random.Generator,
    *,
    n_u: int = 4,
    n_v: int = 4,
    tile_px: int = 25,
    base=0.75,
    var=0.05,
    grout=0.45,
    grout_px=1,
) -> np.ndarray:
    """Square tiles with grout lines, one tone per tile (periodic)."""
    shape = (n_v * tile_px, n_u * tile_px)
    tone = base + var * rng.standard_normal((n_v, n_u))
    img = np.kron(tone, np.ones((tile_px, tile_px)))
    img += 0.02 * _grain(rng, shape, 0.3, 1.0)
    for k in range(n_v):
        img[k * tile_px : k * tile_px + grout_px, :] = grout
    for k in range(n_u):
        img[:, k * tile_px : k * tile_px + grout_px] = grout
    return img.astype(np.float32)


def wood_panels(rng: np.random.Generator, height_m: float, *, base=0.42, plank_m=0.2):
    """Vertical wooden planks of the full wall height, with grain and dark joints (2 m period)."""
    shape = (_px(height_m), _px(2.0))
    n = round(2.0 / plank_m)
    tone = base + 0.06 * rng.standard_normal(n)
    cols = np.arange(shape[1])
    plank = (cols * n) // shape[1]
    img = np.repeat(tone[plank][None, :], shape[0], axis=0)
    # grain: noise stretched vertically
    g = smooth_noise(rng, (shape[0] // 8 + 1, shape[1]), 1.5)
    g = np.repeat(g, 8, axis=0)[: shape[0]]
    img += 0.035 * g
    img[:, (cols % (shape[1] // n)) == 0] = base * 0.45
    img[-10:] = 0.2
    return img.astype(np.float32)


def door(
    rng: np.random.Generator,
    *,
    width_m: float,
    wall_height_m: float,
    door_height_m: float = 2.05,
    base: float | None = None,
    above: float = 0.7,
    sign: bool = True,
    glass: bool = False,
) -> np.ndarray:
    """A closed door on the full wall height: wooden leaf with its frame, handle, kick plate,
    a name plate; above the leaf the lintel colour (hidden by the lintel segment anyway)."""
    shape = (_px(wall_height_m), _px(width_m))
    h, w = shape
    base = float(rng.uniform(0.18, 0.38)) if base is None else base
    img = np.full(shape, above, dtype=float) + 0.02 * _grain(rng, shape, 1.0, 0.5)
    top = round((1 - door_height_m / wall_height_m) * h)
    leaf = base + 0.025 * _grain(rng, (h - top, w), 1.0, 1.0)
    img[top:] = leaf
    f = 6  # frame width in texels
    frame = min(1.0, base + 0.35)
    img[top : top + f] = frame
    img[top:, :f] = frame
    img[top:, w - f :] = frame

    def row(z: float) -> int:
        return round((1 - z / wall_height_m) * h)

    # kick plate, handle, name plate
    img[row(0.25) : row(0.02), f + 2 : w - f - 2] = 0.6
    hc = w - f - 14
    img[row(1.07) : row(0.98), hc : hc + 8] = 0.85
    if sign:
        c0 = w // 2 - 12
        img[row(1.62) : row(1.50), c0 : c0 + 24] = 0.9
        img[row(1.58) : row(1.55), c0 + 3 : c0 + 3 + int(rng.integers(8, 20))] = 0.15
    if glass:
        img[row(1.9) : row(1.35), w // 2 - 10 : w // 2 + 10] = 1.4
    return img.astype(np.float32)


def window_glass(rng: np.random.Generator, *, width_m: float, height_m: float, level=2.2):
    """Window glass seen from inside: a bright sky (brighter at the top), mullions, transom."""
    shape = (_px(height_m), _px(width_m))
    h, w = shape
    sky = level * (1.0 - 0.25 * np.linspace(0, 1, h))[:, None] * np.ones((1, w))
    sky += 0.08 * level * smooth_noise(rng, shape, 20.0)
    img = sky
    bar = 0.25
    img[:4] = bar
    img[-4:] = bar
    img[:, :4] = bar
    img[:, -4:] = bar
    n = max(1, round(width_m / 1.2))
    for k in range(1, n):
        c = int(k * w / n)
        img[:, c - 3 : c + 3] = bar
    t = int(0.28 * h)
    img[t - 3 : t + 3] = bar
    return img.astype(np.float32)


def poster(rng: np.random.Generator, *, width_m: float, height_m: float) -> np.ndarray:
    """A poster or notice: blocks, stripes, a disc, a title bar and lines of text-like marks.

    Each call draws a different layout and contrast, so that posters make places
    recognisable, as posters did in the thesis's corridors.
    """
    per_m = 200
    shape = (_px(height_m, per_m), _px(width_m, per_m))
    h, w = shape
    bg = float(rng.choice([rng.uniform(0.08, 0.3), rng.uniform(0.6, 0.95)]))
    ink = 0.9 if bg < 0.5 else 0.08
    img = np.full(shape, bg) + 0.015 * smooth_noise(rng, shape, 3.0)
    style = int(rng.integers(0, 4))
    if style == 0:  # stripes
        n = int(rng.integers(3, 9))
        vertical = bool(rng.integers(0, 2))
        for k in range(n):
            if k % 2 == 0:
                if vertical:
                    _rect(img, 0.25, 0.95, k / n, (k + 1) / n, rng.uniform(0, 1))
                else:
                    _rect(
                        img, 0.25 + 0.7 * k / n, 0.25 + 0.7 * (k + 1) / n, 0, 1, rng.uniform(0, 1)
                    )
    elif style == 1:  # disc
        rr, cc = np.mgrid[0:h, 0:w]
        cy, cx = rng.uniform(0.35, 0.65) * h, rng.uniform(0.3, 0.7) * w
        rad = rng.uniform(0.18, 0.35) * min(h, w)
        img[(rr - cy) ** 2 + (cc - cx) ** 2 < rad**2] = rng.uniform(0, 1)
        img[(rr - cy) ** 2 + (cc - cx) ** 2 < (0.5 * rad) ** 2] = rng.uniform(0, 1)
    elif style == 2:  # blocks
        for _ in range(int(rng.integers(2, 6))):
            r0, c0 = rng.uniform(0.2, 0.8), rng.uniform(0, 0.7)
            _rect(
                img,
                r0,
                r0 + rng.uniform(0.08, 0.3),
                c0,
                c0 + rng.uniform(0.15, 0.5),
                rng.uniform(0, 1),
            )
    else:  # mostly text (a notice)
        _text_lines(rng, img, (0.22, 0.92, 0.08, 0.92), ink=ink, line_px=5, gap_px=6)
    # title bar and the text block
    _rect(img, 0.04, 0.17, 0.06, rng.uniform(0.5, 0.94), ink)
    if style != 3:
        _text_lines(rng, img, (0.80, 0.96, 0.08, 0.9), ink=ink, line_px=4, gap_px=4)
    img[:3] = img[-3:] = 0.5
    img[:, :3] = img[:, -3:] = 0.5
    return np.clip(img, 0.02, 0.98).astype(np.float32)


def cork_board(rng: np.random.Generator, *, width_m: float, height_m: float) -> np.ndarray:
    """A notice board: cork with a wooden frame and pinned sheets of text."""
    per_m = 200
    shape = (_px(height_m, per_m), _px(width_m, per_m))
    h, w = shape
    img = 0.42 + 0.05 * _grain(rng, shape, 0.6, 1.0)
    for _ in range(int(rng.integers(4, 10))):
        sh, sw = rng.uniform(0.2, 0.4), rng.uniform(0.12, 0.25) * h / w * 1.4
        r0, c0 = rng.uniform(0.05, 0.95 - sh), rng.uniform(0.03, 0.97 - sw)
        sheet = img[int(r0 * h) : int((r0 + sh) * h), int(c0 * w) : int((c0 + sw) * w)]
        sheet[:] = rng.uniform(0.75, 0.95)
        _text_lines(rng, sheet, (0.1, 0.9, 0.1, 0.9), ink=0.15, line_px=3, gap_px=4)
    f = 8
    img[:f] = img[-f:] = 0.3
    img[:, :f] = img[:, -f:] = 0.3
    return img.astype(np.float32)


def whiteboard(rng: np.random.Generator, *, width_m: float, height_m: float) -> np.ndarray:
    per_m = 150
    shape = (_px(height_m, per_m), _px(width_m, per_m))
    img = 0.93 + 0.01 * smooth_noise(rng, shape, 30.0)
    for _ in range(int(rng.integers(2, 5))):  # faded marker scribbles
        _text_lines(
            rng, img[int(rng.uniform(0.1, 0.6) * shape[0]) :], (0.0, 0.25, 0.1, 0.8), ink=0.5
        )
    f = 5
    img[:f] = img[-f:] = 0.6
    img[:, :f] = img[:, -f:] = 0.6
    return img.astype(np.float32)


def fabric(rng: np.random.Generator, *, width_m: float, height_m: float, base=0.22, seat_m=0.42):
    """A couch face: upholstery with cushion seams, a darker seat line and the legs' shadow."""
    shape = (_px(height_m), _px(width_m))
    h, w = shape
    img = base + 0.03 * _grain(rng, shape, 0.7, 1.0)
    n = max(1, round(width_m / 0.65))
    for k in range(1, n):
        img[:, int(k * w / n) - 1 : int(k * w / n) + 1] = base * 0.55
    seat = round((1 - seat_m / height_m) * h)
    img[seat - 2 : seat + 2] = base * 0.5
    img[-6:] = 0.06
    return img.astype(np.float32)


def cabinet(rng: np.random.Generator, *, width_m: float, height_m: float, metal: bool = True):
    """A cabinet front: two doors (metal grey or wood) with handles and a plinth."""
    shape = (_px(height_m), _px(width_m))
    h, w = shape
    base = float(rng.uniform(0.55, 0.75)) if metal else float(rng.uniform(0.3, 0.45))
    img = base + (0.01 if metal else 0.03) * _grain(rng, shape, 1.0, 0.6)
    img[:, w // 2 - 1 : w // 2 + 1] = base * 0.5
    img[:3] = img[:, :3] = img[:, -3:] = base * 0.6
    hr = int(0.5 * h)
    img[hr - 8 : hr + 8, w // 2 - 6 : w // 2 - 3] = 0.15
    img[hr - 8 : hr + 8, w // 2 + 3 : w // 2 + 6] = 0.15
    img[-5:] = 0.1
    return img.astype(np.float32)


def plant(rng: np.random.Generator, *, width_m: float, height_m: float, pot_m=0.4):
    """A plant pot: a terracotta pot below and dark foliage of bright and dark leaves above."""
    shape = (_px(height_m), _px(width_m))
    h, w = shape
    img = 0.25 + 0.08 * np.tanh(1.5 * smooth_noise(rng, shape, 4.0))
    pot = round((1 - pot_m / height_m) * h)
    img[pot:] = 0.45 + 0.02 * _grain(rng, (h - pot, w), 0.5, 1.0)
    img[pot : pot + 4] = 0.3
    return np.clip(img, 0.02, 1).astype(np.float32)


def column(rng: np.random.Generator, *, width_m: float, height_m: float, base=0.62):
    """A concrete column face: fair-faced concrete with formwork lines and tie holes."""
    shape = (_px(height_m), _px(width_m))
    h, _w = shape
    img = base + 0.04 * _grain(rng, shape, 1.0, 0.8)
    for z in np.arange(0.6, height_m, 0.6):
        r = round((1 - z / height_m) * h)
        img[max(0, r - 1) : r + 1] = base * 0.8
    img[-8:] = 0.3
    return img.astype(np.float32)


def stairs_front(rng: np.random.Generator, *, width_m: float, height_m: float, riser_m=0.17):
    """Stairs seen from the front: light risers, dark nosings; the railing as a dark band."""
    shape = (_px(height_m), _px(width_m))
    h, _w = shape
    img = 0.68 + 0.03 * _grain(rng, shape, 0.5, 1.0)
    z = np.linspace(height_m, 0, h)
    step = np.floor(z / riser_m)
    frac = z / riser_m - step
    img[frac > 0.82] = 0.25
    img[frac < 0.15] = 0.5
    img[:, :4] = img[:, -4:] = 0.15
    return img.astype(np.float32)


def stairs_side(rng: np.random.Generator, *, width_m: float, height_m: float):
    """The side (stringer) of a stair flight with its handrail posts."""
    shape = (_px(height_m), _px(width_m))
    _h, w = shape
    img = 0.55 + 0.03 * _grain(rng, shape, 1.0, 0.7)
    for c in range(0, w, 12):
        img[:, c : c + 2] = 0.2  # balusters
    img[-6:] = 0.25
    return img.astype(np.float32)


# --- floors and ceilings (textures in plan: rows along y, columns along x) --------------


def floor_tiles(rng: np.random.Generator, *, tile_m=0.5, n=4, base=0.5, var=0.04, grout=None):
    """Floor tiles (64 texels per metre), thin grout lines a little darker than the tiles."""
    px = max(8, round(tile_m * 64))
    grout = base * 0.75 if grout is None else grout
    return tiles(rng, n_u=n, n_v=n, tile_px=px, base=base, var=var, grout=grout, grout_px=1)


def terrazzo(rng: np.random.Generator, *, size_px=128, base=0.5):
    """Terrazzo (128 texels per period): a mid grey with light and dark chips."""
    shape = (size_px, size_px)
    img = base + 0.03 * smooth_noise(rng, shape, 6.0)
    chips = smooth_noise(rng, shape, 0.8)
    img[chips > 2.2] = base + 0.12
    img[chips < -2.3] = base - 0.12
    return img.astype(np.float32)


def linoleum(rng: np.random.Generator, *, size_px=128, base=0.4):
    shape = (size_px, size_px)
    img = base + 0.035 * smooth_noise(rng, shape, 10.0) + 0.01 * smooth_noise(rng, shape, 1.0)
    img[:2] = base * 0.7  # seams of the sheets
    return img.astype(np.float32)


def ceiling(
    rng: np.random.Generator,
    *,
    tile_m=0.6,
    n=4,
    lamp: tuple[int, int] | None = (1, 2),
    base=0.75,
    lamp_level=2.4,
    px_per_tile=24,
):
    """Suspended ceiling tiles with one lamp panel per period (``n`` × ``n`` tiles).

    ``lamp = (rows, cols)`` of tiles the lamp panel covers, centred in the period; None for a
    plain ceiling. Lamps are emissive (above 1), so they saturate in the images.
    """
    img = tiles(
        rng, n_u=n, n_v=n, tile_px=px_per_tile, base=base, var=0.015, grout=base * 0.7
    ).astype(float)
    if lamp is not None:
        s = n * px_per_tile
        lr, lc = lamp[0] * px_per_tile, lamp[1] * px_per_tile
        r0, c0 = (s - lr) // 2, (s - lc) // 2
        img[r0 : r0 + lr, c0 : c0 + lc] = lamp_level
        img[r0 : r0 + lr, c0 : c0 + lc][:, :: max(1, px_per_tile // 3)] = lamp_level * 0.7
    return img.astype(np.float32)
