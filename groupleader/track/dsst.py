"""DSST leader tracker (paper 5.1): discriminative correlation filters for translation and scale.

Danelljan, Häger, Khan, Felsberg, "Accurate scale estimation for robust visual tracking", BMVC
2014. The paper ran dlib's ``correlation_tracker``; this is our own implementation in numpy and
OpenCV. Both learn, per feature channel l, the filter of eq. (5) in the running form of eq. (6):

    A_t^l = (1 - eta) A_{t-1}^l + eta conj(G) F_t^l
    B_t   = (1 - eta) B_{t-1}   + eta sum_k conj(F_t^k) F_t^k
    y     = IFFT( sum_l conj(A^l) Z^l / (B + lambda) )

once for translation (2-D, over a padded patch) and once for scale (1-D, over S scale samples).

Differences from dlib (``dlib/image_processing/correlation_tracker.h``), which uses a 64x64 chip
of 1.4x the box (aspect stretched), 31-channel FHOG at cell size 1 plus grey, an exp(-d/3)
target, lambda 0.001 and 32 scales of 23x23 chips: we keep the chip's aspect ratio and bound its
area (not its side, so tall narrow people keep enough cells across), pool gradient-orientation
histograms in 4x4 cells (as fDSST, Danelljan et al. TPAMI 2017) plus lightness and two colour
channels (Lab a*, b*: crossing pedestrians differ more in colour than in shape), use the paper's
Gaussian target, lambda 0.01 and 33 scales, interpolate both peaks, and correlate
a second time at the estimate (``refine_steps``) for sub-pixel accuracy. All parameters are in
:class:`groupleader.track.params.DSSTParams`. The scale filter follows slow changes (a quarter of a step,
0.5 %/frame, within 2 % over 30 frames) and ignores a walker's stride (both checked on synthetic scenes).
Known limit: with the chip bounded to ``max_chip_area``, a tall person's cells are ~15 image px,
and motions well under a cell (a few px a frame) are under-estimated (correlation peaks lock to
whole cells), so a slow walker is followed ~1-2 px behind.
"""

from __future__ import annotations

import functools
import math

import cv2
import numpy as np

from groupleader.detect.motion import to_gray
from groupleader.track.params import DSSTParams

Box = tuple[float, float, float, float]


@functools.lru_cache(maxsize=256)
def _tent(n_pixels: int, cell_size: int, *, transposed: bool = False) -> np.ndarray:
    """(cells, pixels) bilinear pooling weights: each pixel shares itself between the two
    nearest cell centres (Dalal-Triggs spatial interpolation), so features shift smoothly.
    Cached (read-only): the same few chip sizes recur every frame. ``transposed`` gives the
    (pixels, cells) matrix C-contiguous: OpenBLAS multiplies by a transposed view ~100x slower."""
    centres = (np.arange(n_pixels // cell_size) + 0.5) * cell_size - 0.5
    d = np.abs(np.arange(n_pixels)[None, :] - centres[:, None]) / cell_size
    weights = np.maximum(0.0, 1.0 - d).astype(np.float32)
    if transposed:
        weights = np.ascontiguousarray(weights.T)
    weights.flags.writeable = False
    return weights


def cell_features(patches: np.ndarray, *, cell_size: int, n_orientations: int,
                  extra: np.ndarray | None = None) -> np.ndarray:
    """HOG-style cell features of grey patches.

    patches: (N, H, W) float32 grey in [0, 1], H and W multiples of ``cell_size``.
    Returns (N, n_orientations + 1, H / cell, W / cell) float32: unsigned gradient-orientation
    histograms (magnitude-weighted, bilinear in orientation and space) normalised by the gradient
    energy of the 3x3 cell neighbourhood and truncated at 0.2 (Dalal-Triggs), plus the cell's
    mean grey level minus 0.5, plus (when given) the cell means of the ``extra`` channels
    (N, E, H, W) float32, e.g. colour: then (N, n_orientations + 1 + E, H / cell, W / cell).
    """
    n, h, w = patches.shape
    k = n_orientations
    gx = np.empty_like(patches)
    gy = np.empty_like(patches)
    np.subtract(patches[:, :, 2:], patches[:, :, :-2], out=gx[:, :, 1:-1])
    np.subtract(patches[:, 2:, :], patches[:, :-2, :], out=gy[:, 1:-1, :])
    gx[:, :, [0, -1]] = 0.0
    gy[:, [0, -1], :] = 0.0
    # OpenCV's polar conversion: ~0.01 degree accurate and far cheaper than arctan2 and %.
    mag, angle = cv2.cartToPolar(gx.reshape(-1, w), gy.reshape(-1, w))
    theta = angle.ravel() * np.float32(k / np.pi)  # signed angle in bins [0, 2k)
    low = theta.astype(np.int32)
    frac = theta - low
    low %= k  # unsigned: opposite gradients share a bin
    high = low + 1
    high[high == k] = 0
    mag = mag.ravel()
    # Channel-major maps (K + 1, N * H * W): orientation votes, then grey. Flat indices: numpy
    # scatters 1-D indices markedly faster than (row, column) pairs.
    size = n * h * w
    maps = np.zeros((k + 1) * size, np.float32)
    pixels = np.arange(size, dtype=np.int32)
    upper = mag * frac
    maps[low * size + pixels] = mag - upper
    maps[high * size + pixels] += upper
    maps = maps.reshape(k + 1, size)
    maps[k] = patches.ravel()
    if extra is not None:  # (N, E, H, W) -> appended as cell means
        maps = np.concatenate([maps, extra.transpose(1, 0, 2, 3).reshape(-1, size)], axis=0)
    e = maps.shape[0] - k - 1
    ty, txt = _tent(h, cell_size), _tent(w, cell_size, transposed=True)
    ch, cw = ty.shape[0], txt.shape[1]
    # Separable pooling as two plain matrix products: columns, then rows.
    cols = (maps.reshape(-1, w) @ txt).reshape(k + 1 + e, n, h, cw)
    rows = ty @ cols.transpose(2, 0, 1, 3).reshape(h, -1)  # (ch, (K + 1) N cw)
    pooled = rows.reshape(ch, k + 1 + e, n, cw).transpose(2, 1, 0, 3)  # (N, K + 1, ch, cw)
    hist, grey = pooled[:, :k], pooled[:, k]
    energy = (hist * hist).sum(axis=1)  # (N, ch, cw)
    # 3x3 neighbourhood sum of the energy, edges replicated: a cheap stand-in for HOG blocks.
    padded = np.pad(energy, ((0, 0), (1, 1), (1, 1)), mode="edge")
    block = sum(padded[:, i : i + ch, j : j + cw] for i in range(3) for j in range(3))
    out = np.empty((n, k + 1 + e, ch, cw), np.float32)
    np.minimum(hist / (np.sqrt(block / 9.0)[:, None] + 1e-4), 0.2, out=out[:, :k])
    norm = ty.sum(axis=1)[:, None] * txt.sum(axis=0)[None, :]  # pooled weight per cell
    out[:, k] = grey / norm - 0.5
    if e:
        out[:, k + 1 :] = pooled[:, k + 1 :] / norm
    return out


def crop_resized(image: np.ndarray, cx: float, cy: float, w: float, h: float, out_w: int, out_h: int,
                 *, color: bool = False):
    """Cut the (w, h) region centred at (cx, cy) from ``image`` and resample to (out_h, out_w).

    image: (H, W, 3) uint8 BGR or (H, W) uint8 grey; only the region is converted, so the cost
    does not grow with the frame. The region is snapped to whole pixels (edges replicated outside
    the image). Returns the grey patch (out_h, out_w) float32 in [0, 1] (with ``color`` and a BGR
    image: the BGR patch (out_h, out_w, 3) float32 in [0, 1]) and the snapped region's true centre
    and pixel size ``(cx', cy', sx, sy)`` so that chip pixel offsets map back exactly:
    image = c' + d * s.
    """
    x0 = int(math.floor(cx - w / 2.0 + 0.5))
    y0 = int(math.floor(cy - h / 2.0 + 0.5))
    x1 = x0 + max(1, int(round(w)))
    y1 = y0 + max(1, int(round(h)))
    H, W = image.shape[:2]
    region = image[max(y0, 0) : min(y1, H), max(x0, 0) : min(x1, W)]
    if region.size == 0:  # entirely outside: the nearest edge pixel, replicated
        yy, xx = min(max(y0, 0), H - 1), min(max(x0, 0), W - 1)
        region = image[yy : yy + 1, xx : xx + 1]
        top, bottom, left, right = 0, y1 - y0 - 1, 0, x1 - x0 - 1
    else:
        top, bottom = max(0, -y0), max(0, y1 - H)
        left, right = max(0, -x0), max(0, x1 - W)
    if top or bottom or left or right:
        region = cv2.copyMakeBorder(region, top, bottom, left, right, cv2.BORDER_REPLICATE)
    shrink = (x1 - x0) > out_w or (y1 - y0) > out_h
    patch = cv2.resize(region, (out_w, out_h), interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)
    frame = ((x0 + x1) / 2.0, (y0 + y1) / 2.0, (x1 - x0) / out_w, (y1 - y0) / out_h)
    if color and patch.ndim == 3:
        return patch.astype(np.float32) * (1.0 / 255.0), frame
    return _gray(patch), frame


def _peak_offset(values: np.ndarray, index: int) -> float:
    """Sub-sample peak by a parabola through the maximum and its circular neighbours."""
    n = len(values)
    left, mid, right = values[(index - 1) % n], values[index], values[(index + 1) % n]
    denom = left - 2.0 * mid + right
    return 0.0 if denom >= 0 else float(np.clip(0.5 * (left - right) / denom, -0.5, 0.5))


def _wrap(index: float, n: int) -> float:
    """Circular index -> signed displacement in [-n/2, n/2)."""
    return index - n if index >= n / 2.0 else index


def psr(response: np.ndarray, peak: tuple[int, int], *, exclude: int) -> float:
    """Peak-to-sidelobe ratio (Bolme et al. 2010): (peak - mean) / std outside a window.

    response: (h, w) circular correlation response; the (2 exclude + 1)^2 window around ``peak``
    (with wrap-around) is left out of the sidelobe.
    """
    h, w = response.shape
    mask = np.ones((h, w), bool)
    rows = np.arange(peak[0] - exclude, peak[0] + exclude + 1) % h
    cols = np.arange(peak[1] - exclude, peak[1] + exclude + 1) % w
    mask[np.ix_(rows, cols)] = False
    side = response[mask]
    if side.size < 2:
        return 0.0
    return float((response[peak] - side.mean()) / (side.std() + 1e-12))


class DSSTTracker:
    """Single-target DSST tracker (Danelljan 2014), deterministic.

    ``init(image, box)`` learns the filters on the first frame; ``update(image)`` returns the new
    box ``(x, y, w, h)`` and the peak-to-sidelobe ratio of the translation response (higher =
    more confident; dlib's ``update`` returns the same quantity with its own feature scale).
    ``psr`` holds the latest value (after ``init``: the filter's PSR on its training sample).
    """

    def __init__(self, *, params: DSSTParams = DSSTParams()):
        self.params = params
        self._ready = False

    # --- geometry fixed at init ------------------------------------------------------------
    def _setup(self, w: float, h: float) -> None:
        p = self.params
        cs = p.cell_size
        self._base = np.array([w, h], float)  # target size at scale 1
        pad = self._base * (1.0 + p.padding)
        # Chip resolution: the padded patch shrunk (never enlarged) so its area fits
        # max_chip_area, aspect kept (a tall narrow person gets as many cells as a square
        # target, not a quarter of them); at least 2 cells per side.
        ratio = min(1.0, math.sqrt(p.max_chip_area / float(pad.prod())))
        cells = np.maximum(2, np.round(pad * ratio / cs)).astype(int)
        self._chip = cells * cs  # (cw, ch) chip pixels
        self._chip_scale = pad / self._chip  # image px per chip px at scale 1
        cw, ch = cells
        self._window = np.outer(np.hanning(ch + 2)[1:-1], np.hanning(cw + 2)[1:-1]).astype(np.float32)
        # Desired response: Gaussian peaked at zero displacement (index 0, circular).
        target_cells = self._base / self._chip_scale / cs
        sigma = math.sqrt(float(target_cells.prod())) * p.output_sigma_factor
        sigma = max(sigma, 0.5)  # below half a cell the target is a single sample: keep it smooth
        ys = np.fft.fftfreq(ch, 1.0 / ch)
        xs = np.fft.fftfreq(cw, 1.0 / cw)
        g = np.exp(-0.5 * (ys[:, None] ** 2 + xs[None, :] ** 2) / sigma**2)
        self._G = np.fft.rfft2(g)
        self._fy = np.fft.fftfreq(ch, 1.0 / ch)  # integer frequencies, for the shift ramps
        self._fx = np.arange(cw // 2 + 1)
        self._exclude = max(1, int(round(2.5 * sigma)))
        # The target's own cells in the chip (the padding's background left out), for likeness().
        self._target_mask = np.zeros((ch, cw), np.float32)
        tw, th = (max(1, int(round(v))) for v in target_cells)
        x0, y0 = (cw - min(tw, cw)) // 2, (ch - min(th, ch)) // 2
        self._target_mask[y0 : y0 + min(th, ch), x0 : x0 + min(tw, cw)] = 1.0
        # Scale samples: factors a^n, n = -(S-1)/2 .. (S-1)/2, each resized to the scale model.
        n = p.n_scales
        self._scale_exps = np.arange(n) - (n - 1) / 2.0
        self._scale_factors = p.scale_step**self._scale_exps
        area = float(self._base.prod())
        shrink = min(1.0, math.sqrt(p.scale_model_max_area / area))
        scs = p.scale_cell_size
        self._scale_model = np.maximum(2, np.round(self._base * shrink / scs)).astype(int) * scs
        s_sigma = math.sqrt(n) * p.scale_sigma_factor
        gs = np.exp(-0.5 * (np.fft.fftfreq(n, 1.0 / n) ** 2) / s_sigma**2)
        self._Gs = np.fft.fft(gs)
        self._fs = np.fft.fftfreq(n, 1.0 / n)
        self._scale_window = np.hanning(n + 2)[1:-1].astype(np.float32)

    # --- features --------------------------------------------------------------------------
    def _translation_features(self, image, cx, cy, scale, mask=None):
        """FFT of the windowed features of the padded patch: (C, ch, cw // 2 + 1) complex.

        With ``color_weight`` > 0 (and a BGR image) the patch is converted to CIE Lab: HOG and
        the grey channel come from L / 100 (in [0, 1]), and a*, b* / 100 (about [-0.8, 0.8]),
        scaled by the weight, are two more channels.
        """
        p = self.params
        size = self._chip * self._chip_scale * scale
        color = p.color_weight > 0 and image.ndim == 3
        patch, frame = crop_resized(image, cx, cy, size[0], size[1], int(self._chip[0]), int(self._chip[1]),
                                    color=color)
        extra = None
        if color:
            lab = cv2.cvtColor(patch, cv2.COLOR_BGR2Lab)
            patch = lab[:, :, 0] * 0.01
            extra = (lab[:, :, 1:].transpose(2, 0, 1) * (p.color_weight / 100.0))[None]
        feats = cell_features(patch[None], cell_size=p.cell_size, n_orientations=p.n_orientations, extra=extra)[0]
        return np.fft.rfft2(feats * (self._window if mask is None else self._window * mask)), frame

    def _scale_features(self, image, cx, cy, scale):
        """FFT over scales of the S scale samples' features: (S, d) complex (Danelljan 2014 s.3.2).

        The largest sample is cut once and resampled to the scale model times a^((S-1)/2) (area
        averaging, so big targets do not alias); every sample is then a sub-pixel-exact affine
        warp of that crop to the scale model size.
        """
        p = self.params
        mw, mh = int(self._scale_model[0]), int(self._scale_model[1])
        fmax = float(self._scale_factors[-1])
        big = self._base * scale * fmax
        bw, bh = max(2, int(math.ceil(mw * fmax))), max(2, int(math.ceil(mh * fmax)))
        region, (bx, by, sx, sy) = crop_resized(image, cx, cy, big[0], big[1], bw, bh)
        # (cx, cy) in the crop's pixel frame (pixel centres at integers).
        ox = (cx - bx) / sx + bw / 2.0 - 0.5
        oy = (cy - by) / sy + bh / 2.0 - 0.5
        patches = np.empty((p.n_scales, mh, mw), np.float32)
        for i, f in enumerate(self._scale_factors):
            kx = self._base[0] * scale * f / sx / mw  # crop px per model px
            ky = self._base[1] * scale * f / sy / mh
            m = np.array([[kx, 0.0, ox - kx * (mw - 1) / 2.0], [0.0, ky, oy - ky * (mh - 1) / 2.0]])
            cv2.warpAffine(region, m, (mw, mh), dst=patches[i],
                           flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_REPLICATE)
        feats = cell_features(patches, cell_size=p.scale_cell_size, n_orientations=p.n_orientations)
        feats = feats.reshape(p.n_scales, -1) * self._scale_window[:, None]
        return np.fft.fft(feats, axis=0)

    # --- API ------------------------------------------------------------------------------
    def init(self, image: np.ndarray, box: Box) -> None:
        """Learn the filters from ``image`` (H, W, 3) uint8 BGR around ``box`` = (x, y, w, h)."""
        x, y, w, h = (float(v) for v in box)
        if not (w > 0 and h > 0):
            raise ValueError(f"box must have positive size, got {box}")
        self._setup(w, h)
        self._center = np.array([x + w / 2.0, y + h / 2.0])
        self._scale = 1.0
        H, W = image.shape[:2]
        # Scale bounds as in Danelljan's code: >= 5 px per side, at most the image.
        self._min_scale = min(1.0, 5.0 / self._base.min())
        self._max_scale = max(1.0, min(W / self._base[0], H / self._base[1]))
        F, (fx, fy, sx, sy) = self._translation_features(image, *self._center, self._scale)
        # The patch is cut on whole pixels: put the desired peak on the box centre, not the cut's.
        cells = (self._center - (fx, fy)) / (self.params.cell_size * np.array([sx, sy]))
        self._A = np.conj(self._G * self._ramp(cells[1], cells[0]))[None] * F
        self._B = (F.real**2 + F.imag**2).sum(axis=0)
        # PSR of the filter on its own training sample: the confidence reported for the init frame.
        own = np.fft.irfft2((np.conj(self._A) * F).sum(axis=0) / (self._B + self.params.regularization),
                            s=self._window.shape)
        self.psr = psr(own, np.unravel_index(int(np.argmax(own)), own.shape), exclude=self._exclude)
        # The first frame's filter, kept to tell later whether a box still looks like the target.
        self._A0, self._B0, self._peak0 = self._A.copy(), self._B.copy(), max(float(own.max()), 1e-12)
        Fs = self._scale_features(image, *self._center, self._scale)
        self._As = np.conj(self._Gs)[:, None] * Fs
        self._Bs = (Fs.real**2 + Fs.imag**2).sum(axis=1)
        self._ready = True
        self._peak0_target = max(self._first_look(image, box, self._target_mask), 1e-12)

    def update(self, image: np.ndarray) -> tuple[Box, float]:
        """Track into ``image`` (H, W, 3) uint8 BGR. Returns ((x, y, w, h), PSR).

        As dlib does, the filters learn from the samples already extracted for detection, with
        the desired responses moved to the detected translation / scale (a phase ramp in the
        Fourier domain), instead of cutting the samples a second time as Danelljan's code does:
        half the feature work for the same update rule.
        """
        if not self._ready:
            raise RuntimeError("DSSTTracker.update() called before init()")
        p = self.params
        # Translation: correlate at the previous position and scale; optionally again at the
        # estimate, where the residual peak is near zero and its interpolation most accurate.
        ch, cw = self._window.shape
        for step in range(1 + p.refine_steps):
            Z, (fx, fy, sx, sy) = self._translation_features(image, *self._center, self._scale)
            spec = (np.conj(self._A) * Z).sum(axis=0) / (self._B + p.regularization)
            coarse = np.fft.irfft2(spec, s=(ch, cw))
            r, c = np.unravel_index(int(np.argmax(coarse)), coarse.shape)
            if step == 0:
                confidence = self.psr = psr(coarse, (r, c), exclude=self._exclude)
            dy, dx = self._fine_peak(spec, (r, c))  # in cells
            self._center = np.array([fx + dx * p.cell_size * sx, fy + dy * p.cell_size * sy])
        # Scale: correlate the scale pyramid at the new position.
        Zs = self._scale_features(image, *self._center, self._scale)
        sresp = np.fft.ifft((np.conj(self._As) * Zs).sum(axis=1) / (self._Bs + p.scale_regularization)).real
        k = int(np.argmax(sresp))
        shift = _wrap(k + _peak_offset(sresp, k), p.n_scales)
        self._scale = float(np.clip(self._scale * p.scale_step**shift, self._min_scale, self._max_scale))
        # Learn (eq. 6) from the detection samples, desired responses moved to the detection.
        eta = p.learning_rate
        self._A = (1 - eta) * self._A + eta * np.conj(self._G * self._ramp(dy, dx))[None] * Z
        self._B = (1 - eta) * self._B + eta * (Z.real**2 + Z.imag**2).sum(axis=0)
        sramp = np.exp(-2j * np.pi * self._fs * shift / p.n_scales)
        if p.scale_resample:
            Zs = self._scale_features(image, *self._center, self._scale)
            sramp = 1.0
        eta_s = p.scale_learning_rate
        self._As = (1 - eta_s) * self._As + eta_s * np.conj(self._Gs * sramp)[:, None] * Zs
        self._Bs = (1 - eta_s) * self._Bs + eta_s * (Zs.real**2 + Zs.imag**2).sum(axis=1)
        return self.box, confidence

    def similarity(self, image: np.ndarray, box: Box) -> float:
        """How much the patch around ``box`` (x, y, w, h) in ``image`` looks like the target as it
        was learned on the first frame: the peak of that filter's response within the Gaussian
        target's reach of the box centre, relative to its peak on its own training sample (about
        1 for the same appearance, near 0 for an unlike one). The current scale is used."""
        if not self._ready:
            raise RuntimeError("DSSTTracker.similarity() called before init()")
        return self._first_look(image, box, None) / self._peak0

    def likeness(self, image: np.ndarray, box: Box) -> float:
        """As :meth:`similarity`, on the box's own cells only: the padding around the target
        (background, which stays put when the target walks off and leaves the box behind) is
        masked out of the patch. About 1 for the target as first seen; the box left on the
        background its target stood in front of scores lower here than in ``similarity``."""
        if not self._ready:
            raise RuntimeError("DSSTTracker.likeness() called before init()")
        return self._first_look(image, box, self._target_mask) / self._peak0_target

    def _first_look(self, image: np.ndarray, box: Box, mask: np.ndarray | None) -> float:
        """Peak of the first frame's filter on the patch around ``box`` (features times
        ``mask``), within the Gaussian target's reach of the box centre."""
        x, y, w, h = (float(v) for v in box)
        Z, _ = self._translation_features(image, x + w / 2.0, y + h / 2.0, self._scale, mask=mask)
        ch, cw = self._window.shape
        resp = np.fft.irfft2((np.conj(self._A0) * Z).sum(axis=0) / (self._B0 + self.params.regularization), s=(ch, cw))
        reach = np.arange(-self._exclude, self._exclude + 1)
        return float(resp[np.ix_(reach % ch, reach % cw)].max())

    def _ramp(self, dy: float, dx: float) -> np.ndarray:
        """Fourier phase ramp moving the desired response by (dy, dx) cells (rfft2 layout)."""
        ch, cw = self._window.shape
        return np.exp(-2j * np.pi * (self._fy[:, None] * dy / ch + self._fx[None, :] * dx / cw))

    def _fine_peak(self, spec: np.ndarray, peak: tuple[int, int]) -> tuple[float, float]:
        """Peak in cells, refined on the response upsampled to chip pixels (trigonometric
        interpolation by zero-padding the spectrum, as fDSST) and then a parabola."""
        ch, cw = self._window.shape
        u = self.params.cell_size
        if u == 1:
            fine = np.fft.irfft2(spec, s=(ch, cw))
        else:
            padded = np.zeros((ch * u, cw * u // 2 + 1), complex)
            top = (ch + 1) // 2
            padded[:top, : spec.shape[1]] = spec[:top]
            padded[ch * u - (ch - top) :, : spec.shape[1]] = spec[top:]
            fine = np.fft.irfft2(padded, s=(ch * u, cw * u))
        # Search the fine grid only near the coarse peak: the spectrum is band-limited anyway.
        fh, fw = fine.shape
        rows = (peak[0] * u + np.arange(-u, u + 1)) % fh
        cols = (peak[1] * u + np.arange(-u, u + 1)) % fw
        local = fine[np.ix_(rows, cols)]
        i, j = np.unravel_index(int(np.argmax(local)), local.shape)
        r, c = int(rows[i]), int(cols[j])
        fr = _wrap(r + _peak_offset(fine[:, c], r), fh)
        fc = _wrap(c + _peak_offset(fine[r, :], c), fw)
        return fr / u, fc / u

    @property
    def box(self) -> Box:
        w, h = self._base * self._scale
        return (float(self._center[0] - w / 2.0), float(self._center[1] - h / 2.0), float(w), float(h))


def _gray(image: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 BGR (or (H, W) grey) -> (H, W) float32 in [0, 1]."""
    return to_gray(image).astype(np.float32) * (1.0 / 255.0)
