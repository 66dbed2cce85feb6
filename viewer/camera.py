"""A look-at perspective camera: automatic framing, parsing from the command line, matrices.

Matrices are numpy row-major float64 (``M @ column_vector``); ``gl_bytes`` turns one into
the column-major float32 bytes a GLSL ``mat4`` uniform expects.
"""
import json
from dataclasses import dataclass, field

import numpy as np

from precompute.errors import InputError

VIEW_DIRECTION = (0.55, 0.35, 1.0)
"""Where the automatic camera looks from, relative to the model's centre: front, a little
right and above (y up), so a model shows its front and one side with soft foreshortening."""
FOV_DEGREES = 35.0
FRAME_MARGIN = 1.08

CAMERA_HELP = (
    "camera as 'EX,EY,EZ,TX,TY,TZ[,UX,UY,UZ[,FOV]]' (eye, target, up, vertical field of "
    "view in degrees) or as JSON, e.g. '{\"eye\": [0, 0, 5], \"target\": [0, 0, 0], "
    "\"up\": [0, 1, 0], \"fov\": 35}'; default: framed on the model's bounding sphere, "
    "seen from the front-right-above (y up)")


@dataclass
class Camera:
    """A perspective camera looking from ``eye`` at ``target``.

    Attributes
    ----------
    eye, target, up : (3,) float64
    fov : float, vertical field of view in degrees
    near, far : float or None; None derives them from the eye-target distance
    """

    eye: np.ndarray
    target: np.ndarray
    up: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))
    fov: float = FOV_DEGREES
    near: float | None = None
    far: float | None = None

    def __post_init__(self):
        self.eye = np.asarray(self.eye, dtype=np.float64).reshape(3)
        self.target = np.asarray(self.target, dtype=np.float64).reshape(3)
        self.up = np.asarray(self.up, dtype=np.float64).reshape(3)
        forward = self.target - self.eye
        if not np.isfinite(np.r_[self.eye, self.target, self.up]).all():
            raise InputError("camera: eye, target and up must be finite numbers")
        if np.linalg.norm(forward) == 0:
            raise InputError("camera: eye and target are the same point")
        if np.linalg.norm(np.cross(forward, self.up)) <= 1e-12 * np.linalg.norm(forward):
            raise InputError("camera: the up vector is parallel to the viewing direction")
        if not 1.0 <= self.fov <= 170.0:
            raise InputError(f"camera: field of view {self.fov} is not within 1..170 degrees")

    @property
    def distance(self):
        return float(np.linalg.norm(self.target - self.eye))

    def view_matrix(self):
        """(4, 4) rigid world-to-eye transform; the eye looks down its -z axis."""
        f = self.target - self.eye
        f /= np.linalg.norm(f)
        s = np.cross(f, self.up)
        s /= np.linalg.norm(s)
        u = np.cross(s, f)
        view = np.eye(4)
        view[0, :3], view[1, :3], view[2, :3] = s, u, -f
        view[:3, 3] = -view[:3, :3] @ self.eye
        return view

    def projection_matrix(self, aspect):
        """(4, 4) OpenGL perspective projection for a viewport of width/height ``aspect``."""
        near = self.near if self.near is not None else self.distance / 100.0
        far = self.far if self.far is not None else self.distance * 100.0
        t = 1.0 / np.tan(np.radians(self.fov) / 2.0)
        proj = np.zeros((4, 4))
        proj[0, 0] = t / aspect
        proj[1, 1] = t
        proj[2, 2] = (far + near) / (near - far)
        proj[2, 3] = 2.0 * far * near / (near - far)
        proj[3, 2] = -1.0
        return proj

    def to_json(self):
        """The camera as the JSON that ``parse_camera`` reads back."""
        return json.dumps({"eye": self.eye.tolist(), "target": self.target.tolist(),
                           "up": self.up.tolist(), "fov": self.fov})


def gl_bytes(matrix):
    """A (4, 4) row-major matrix as column-major float32 bytes for a ``mat4`` uniform."""
    return np.ascontiguousarray(np.asarray(matrix).T, dtype=np.float32).tobytes()


def bounding_sphere(points):
    """Centre of the bounding box and the largest distance of a point from it.

    Returns
    -------
    center : (3,) float64
    radius : float, > 0
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    center = (points.min(axis=0) + points.max(axis=0)) / 2.0
    radius = float(np.linalg.norm(points - center, axis=1).max())
    return center, radius if radius > 0 else 1.0


def frame(points, aspect=1.0, *, direction=VIEW_DIRECTION, up=(0.0, 1.0, 0.0),
          fov=FOV_DEGREES, margin=FRAME_MARGIN):
    """A camera that shows all of ``points`` in a viewport of width/height ``aspect``.

    Parameters
    ----------
    points : (N, 3) float64
    aspect : float
    direction : (3,) the side the camera looks from (need not be unit length)
    """
    center, radius = bounding_sphere(points)
    direction = np.asarray(direction, dtype=np.float64)
    direction /= np.linalg.norm(direction)
    half = np.radians(fov) / 2.0
    # the narrower of the two fields of view decides how far back the sphere fits
    half_narrow = min(half, np.arctan(np.tan(half) * aspect))
    distance = margin * radius / np.sin(half_narrow)
    return Camera(eye=center + distance * direction, target=center, up=up, fov=fov,
                  # room for a deformation to carry the model well beyond its rest sphere
                  near=max(distance - 3.0 * radius, distance * 1e-2),
                  far=distance + 3.0 * radius)


def parse_camera(text):
    """Read a camera from ``--camera``: comma-separated numbers or a JSON object.

    Parameters
    ----------
    text : str, 'EX,EY,EZ,TX,TY,TZ[,UX,UY,UZ[,FOV]]' or '{"eye": [...], "target": [...],
        "up": [...], "fov": 35}' ("up" and "fov" optional)

    Returns
    -------
    Camera
    """
    text = text.strip()
    if text.startswith("{"):
        try:
            spec = json.loads(text)
        except json.JSONDecodeError as exc:
            raise _bad(f"not valid JSON ({exc.msg})", text) from None
        unknown = set(spec) - {"eye", "target", "up", "fov"}
        if unknown:
            raise _bad(f"unknown key {sorted(unknown)[0]!r}; use eye, target, up, fov", text)
        if "eye" not in spec or "target" not in spec:
            raise _bad("JSON needs at least \"eye\" and \"target\"", text)
        try:
            values = {k: np.asarray(v, dtype=np.float64) for k, v in spec.items()}
        except (TypeError, ValueError):
            raise _bad("eye, target and up must be lists of 3 numbers", text) from None
        for key in ("eye", "target", "up"):
            if key in values and values[key].shape != (3,):
                raise _bad(f"{key!r} must be a list of 3 numbers", text)
        if "fov" in values and values["fov"].shape != ():
            raise _bad("'fov' must be one number (degrees)", text)
        return Camera(eye=values["eye"], target=values["target"],
                      up=values.get("up", np.array([0.0, 1.0, 0.0])),
                      fov=float(values.get("fov", FOV_DEGREES)))
    try:
        numbers = [float(v) for v in text.split(",")]
    except ValueError:
        raise _bad(f"expected comma-separated numbers or JSON; {CAMERA_HELP}", text) from None
    if len(numbers) not in (6, 9, 10):
        raise _bad(f"got {len(numbers)} numbers, expected 6 (eye, target), 9 (+ up) or 10 "
                   "(+ fov)", text)
    up = numbers[6:9] if len(numbers) >= 9 else (0.0, 1.0, 0.0)
    fov = numbers[9] if len(numbers) == 10 else FOV_DEGREES
    return Camera(eye=numbers[0:3], target=numbers[3:6], up=up, fov=fov)


def _bad(problem, text):
    """The InputError of a camera text that cannot be read."""
    return InputError(problem, param="camera", value=text)
