"""Colouring a scalar per vertex: viridis for values >= 0, a red ramp for negative ones.

Weights of mean value and Green coordinates can be negative; a separate hue (not a
continuation of viridis) makes such regions unmistakable. The shader side is
``shaders/include/colormap.glsl``: it samples the 2-row lookup table built here.
"""
import numpy as np

LUT_SIZE = 256

# viridis (van der Walt & Smith, CC0): entries 0, 16, ..., 224, 232, 240, 244, 248, 252 and
# 255 of matplotlib's 256-entry table (denser at the end, where blue turns back up);
# linear interpolation between them stays within 0.6 % of the full table
VIRIDIS = np.array([
    [0.267004, 0.004874, 0.329415], [0.282327, 0.094955, 0.417331],
    [0.278826, 0.175490, 0.483397], [0.258965, 0.251537, 0.524736],
    [0.229739, 0.322361, 0.545706], [0.199430, 0.387607, 0.554642],
    [0.172719, 0.448791, 0.557885], [0.149039, 0.508051, 0.557250],
    [0.127568, 0.566949, 0.550556], [0.120638, 0.625828, 0.533488],
    [0.157851, 0.683765, 0.501686], [0.246070, 0.738910, 0.452024],
    [0.369214, 0.788888, 0.382914], [0.515992, 0.831158, 0.294279],
    [0.678489, 0.863742, 0.189503], [0.762373, 0.876424, 0.137064],
    [0.845561, 0.887322, 0.099702], [0.886271, 0.892374, 0.095374],
    [0.926106, 0.897330, 0.104071], [0.964894, 0.902323, 0.123941],
    [0.993248, 0.906157, 0.143936]])
VIRIDIS_AT = np.r_[np.arange(0, 225, 16), 232, 240, 244, 248, 252, 255] / 255.0

# negative weights: from a pale rose just below 0 to a deep crimson at the most negative
NEGATIVE = np.array([[0.98, 0.80, 0.80], [0.90, 0.35, 0.35], [0.55, 0.0, 0.10]])
NEGATIVE_AT = np.array([0.0, 0.5, 1.0])


def _ramp(t, colors, at):
    t = np.clip(np.asarray(t, dtype=np.float64), 0.0, 1.0)
    return np.stack([np.interp(t, at, colors[:, c]) for c in range(3)], axis=-1)


def viridis(t):
    """(...,) in [0, 1] -> (..., 3) float64 RGB."""
    return _ramp(t, VIRIDIS, VIRIDIS_AT)


def negative(t):
    """(...,) in [0, 1] (0 = just below zero, 1 = most negative) -> (..., 3) RGB."""
    return _ramp(t, NEGATIVE, NEGATIVE_AT)


def lookup_table(size=LUT_SIZE):
    """(2, size, 4) uint8: row 0 viridis, row 1 the negative ramp, opaque."""
    t = np.linspace(0.0, 1.0, size)
    rgb = np.stack([viridis(t), negative(t)])
    lut = np.full((2, size, 4), 255, dtype=np.uint8)
    lut[..., :3] = np.round(rgb * 255.0)
    return lut


def value_range(values):
    """(lowest, highest) for the two ramps: (min or -1 if none < 0, max or 1 if none > 0)."""
    values = np.asarray(values, dtype=np.float64)
    low = float(values.min()) if values.size and values.min() < 0 else -1.0
    high = float(values.max()) if values.size and values.max() > 0 else 1.0
    return low, high


def map_values(values, value_range_=None):
    """The colours the shader gives ``values``: (N,) -> (N, 3) float64 RGB (for tests)."""
    values = np.asarray(values, dtype=np.float64)
    low, high = value_range_ or value_range(values)
    return np.where((values >= 0)[:, None], viridis(values / high), negative(values / low))


def weight_values(weights, vertex):
    """The weights of one cage vertex at every point: (N,) float32.

    Parameters
    ----------
    weights : precompute.io.Weights
    vertex : int, a cage vertex index, 0 <= vertex < M
    """
    from precompute.errors import InputError

    if not 0 <= vertex < weights.n_cage:
        raise InputError(f"the cage has vertices 0..{weights.n_cage - 1}", param="color",
                         value=f"weights:{vertex}")
    if not weights.sparse:
        return np.ascontiguousarray(weights.vertex_weights[:, vertex], dtype=np.float32)
    hit = weights.vertex_index == vertex
    return np.where(hit, weights.vertex_value, 0).sum(axis=1).astype(np.float32)
