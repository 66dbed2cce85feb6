"""The interactive viewer: a scene, its GPU objects, the input handlers and the file actions.

``ViewerApp`` draws with the renderer of the headless path (``viewer.deformer.Deformer``,
``viewer.render.Renderer``) into whatever context it is given; ``viewer.window`` makes that
context with glfw and forwards every event here, positions in framebuffer pixels. Keys are
glfw key codes. Every handler is guarded: a user error (a file that does not load, an
edit that cannot be made) becomes a message in the overlay and on stderr, and the window
goes on.
"""
import collections
import contextlib
import functools
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import glfw
import numpy as np

from precompute import io
from precompute.deform import deform as cpu_deform
from precompute.errors import InputError

from . import anim, colormap, context, shaders
from .camera import frame, framed_points, gl_bytes, resolve_up, view_for
from .deformer import MEMORY_LIMIT, Deformer
from .editor import EditError, Editor
from .navigate import KEY_ORBIT_RADIANS, KEY_PAN_PIXELS, Navigator
from .overlay import ERROR_COLOR, MESSAGE_COLOR, Overlay
from .picking import PICK_RADIUS, DepthProbe, Viewport, in_box, pick_nearest, visible_mask
from .render import (BACKGROUND, CAGE_POINT_COLOR, CAGE_POINT_SIZE, SAMPLES, CageOverlay,
                     Offscreen, Renderer, ValueField)

METHOD_LABELS = {"mvc": "MVC", "harmonic": "HC", "green": "GC"}
DRAG_PIXELS = 3.0
"""Mouse motion (framebuffer pixels, at scale 1) that turns a click into a drag."""
MESSAGE_SECONDS = 6.0
FRAME_TIME_WINDOW = 30
"""Frames the reported frame time is the median of."""
SELECTED_COLOR = (1.0, 0.72, 0.05, 1.0)
ACTIVE_COLOR = (1.0, 1.0, 0.55, 1.0)
XRAY_POINT_COLOR = (0.60, 0.15, 0.05, 0.9)
SELECTED_POINT_SIZE = 9.0
WIRE_COLOR = (0.15, 0.15, 0.18, 0.55)
WIRE_DEPTH_BIAS = 2e-4

SHARED_CONTROLS = [
    ("P, F12", "screenshot (PNG)"),
    ("K / Shift+K / Ctrl+K", "add keyframe / drop last / save keyframes"),
    ("Space", "play the keyframes (looping)"),
    ("E", "export the keyframes as PNG frames and a GIF"),
    ("Ctrl+Q", "quit"),
]
"""The keys both modes end their help with."""

CONTROLS = [
    ("left drag on empty space, Alt+left drag", "orbit"),
    ("middle drag, Shift+middle drag", "pan"),
    ("wheel, + / -", "zoom"),
    ("arrows / Shift+arrows", "orbit / pan by steps"),
    ("F, Home", "frame everything"),
    ("left click a cage vertex", "select it"),
    ("Shift+click", "add or remove a vertex"),
    ("Ctrl+left drag, B then drag", "box select (with Shift: add)"),
    ("A", "select all / none"),
    ("left drag a vertex", "move the selection in the view plane"),
    ("G / R / S, then move the mouse", "grab / rotate / scale about the centre"),
    ("X / Y / Z during G R S", "lock to an axis (again: unlock)"),
    ("digits, -, . during G R S", "type the amount (units, degrees, factor)"),
    ("Enter or left click / Esc or right click", "confirm / cancel"),
    ("Ctrl+Z / Ctrl+Shift+Z, Ctrl+Y", "undo / redo"),
    ("Ctrl+R", "reset to the rest cage (undoable)"),
    ("M / Shift+M, 1-9", "next / previous / n-th method"),
    ("C / Shift+C", "cage / cage edges on-off"),
    ("W", "model wireframe"),
    ("V", "colour by the active vertex's weights"),
    ("Alt+Z", "x-ray: pick vertices hidden by the model"),
    ("H, F1 / I", "this help / the status overlay"),
    ("Ctrl+S", "save the deformed model and cage"),
    ("L", "load the cage pose of --pose-file"),
] + SHARED_CONTROLS


@dataclass
class Options:
    """What the command line sets besides the inputs.

    Attributes
    ----------
    out_dir : Path or None; where files are written (default: the current folder)
    pose_file : Path or None; the cage L loads (default: the cage Ctrl+S writes)
    poses : Path or None; the keyframe file loaded at start and written by Ctrl+K
        (default: ``<out_dir>/<model>_poses.npz``)
    mesh_format : "obj" or "ply", the deformed model's format
    fps : float, frames per second of playback export
    samples : int, multisampling of the view (as ``render --samples``)
    path : "auto", "shader" or "cpu", the deformer's path
    memory_limit : int, bytes of GPU memory per deformer
    up : "auto", "x", "y" or "z", the up axis of the automatic camera (``--up``)
    frame : "rest", "deformed" or "both", what the automatic camera frames (``--frame``)
    """

    out_dir: Path | None = None
    pose_file: Path | None = None
    poses: Path | None = None
    mesh_format: str = "obj"
    fps: float = 24.0
    samples: int = SAMPLES
    path: str = "auto"
    memory_limit: int = MEMORY_LIMIT
    up: str = "auto"
    frame: str = "deformed"


class RestCage:
    """The rest cage of a scene: the one all its ``weights`` share."""

    @property
    def rest(self):
        """(M, dim) float64, the rest cage's vertices."""
        return self.weights[0].cage_vertices

    @property
    def cage_faces(self):
        """The rest cage's faces (3D) or polygon order (2D)."""
        return self.weights[0].cage_faces


@dataclass
class Scene(RestCage):
    """The inputs of a viewing: one model, one cage, one or more weights files.

    Attributes
    ----------
    model_path : Path
    points : (N, 3) float64, faces : (F, 3) int64
    weights : list of precompute.io.Weights, all for these points and one cage
    weights_paths : list of Path
    labels : list of str, a short name per weights file (MVC, HC, GC, or the file name)
    raw_to_welded : (R,) int64, the rest cage's weld (for cage files in the raw layout)
    """

    model_path: Path
    points: np.ndarray
    faces: np.ndarray
    weights: list
    weights_paths: list
    labels: list
    raw_to_welded: np.ndarray


def load_scene(model_path, weights_paths):
    """Load a model and weights files, and check they belong together.

    Every file must hold 3D weights for the model's vertices and the same cage (vertices
    and faces); the message of an InputError names the file that does not fit. An image
    file as the model makes the scene of the 2D image mode (``viewer.app2d.ImageScene``).
    """
    model_path = Path(model_path)
    weights_paths = [Path(p) for p in weights_paths]
    if not weights_paths:
        raise InputError("give at least one weights file (.npz)")
    if io.is_image_path(model_path):
        from .app2d import load_image_scene  # app2d builds on this module

        return load_image_scene(model_path, weights_paths)
    points, faces = io.load_mesh(model_path)
    if len(faces) == 0:
        raise InputError(f"{model_path}: has no faces; the viewer draws triangle meshes")
    weights = []
    for path in weights_paths:
        w = io.load_weights(path)
        if w.dim != 3:
            raise InputError(f"{path}: holds 2D (image) weights; give the image they were "
                             f"computed for instead of {model_path}")
        io.check_points_match(w, points, path, model_path)
        if weights:
            check_same_cage(w, path, weights[0], weights_paths[0])
        weights.append(w)
    labels = method_labels(weights, weights_paths)
    raw_to_welded = np.asarray(weights[0].meta.get("cage_raw_to_welded",
                                                   np.arange(weights[0].n_cage)), np.int64)
    return Scene(model_path, points, faces, weights, weights_paths, labels, raw_to_welded)


def check_same_cage(w, path, first, first_path):
    """Refuse weights ``w`` (of file ``path``) made with another cage than ``first``'s."""
    if w.cage_vertices.shape != first.cage_vertices.shape or not np.array_equal(
            w.cage_vertices, first.cage_vertices):
        raise InputError(
            f"{path}: its cage ({w.n_cage} vertices) is not the cage of {first_path} "
            f"({first.n_cage} vertices); compute every weights file with the same cage")
    if not np.array_equal(np.asarray(w.cage_faces), np.asarray(first.cage_faces)):
        raise InputError(f"{path}: its cage faces differ from those of {first_path}; "
                         "compute every weights file with the same cage file")


def method_labels(weights, weights_paths):
    """A short name per weights file: MVC, HC, GC, with the file name where two clash."""
    labels = [METHOD_LABELS.get(w.method, w.method) for w in weights]
    if len(set(labels)) < len(labels):
        labels = [f"{label} ({p.name})" for label, p in zip(labels, weights_paths)]
    return labels


def guarded(handler):
    """Run a handler so that no exception leaves it: errors become messages."""

    @functools.wraps(handler)
    def run(self, *args, **kwargs):
        try:
            return handler(self, *args, **kwargs)
        except (InputError, EditError, shaders.ShaderError) as err:
            self.fail(str(err))
        except OSError as err:
            self.fail(f"{err.filename or 'file'}: {err.strerror or err}")
        except Exception as err:  # a bug must not take the user's edits with it
            traceback.print_exc(file=sys.stderr)
            self.fail(f"internal error ({type(err).__name__}: {err}); the edit goes on")
        return None

    return run


class SceneTarget:
    """The multisampled framebuffer the scene is drawn into, resolved into a texture.

    The same sample count and resolve as ``viewer.render.Offscreen``, so the window shows
    the pixels a headless render writes.
    """

    def __init__(self, ctx, size, samples=SAMPLES):
        self.ctx = ctx
        self.size = (int(size[0]), int(size[1]))
        self.samples = context.check_samples(ctx, samples)
        self._color = ctx.renderbuffer(self.size, 4, samples=self.samples)
        self._depth = ctx.depth_renderbuffer(self.size, samples=self.samples)
        self.fbo = ctx.framebuffer(color_attachments=[self._color], depth_attachment=self._depth)
        self.texture = ctx.texture(self.size, 4)
        self.texture.filter = (ctx.NEAREST, ctx.NEAREST)
        self._resolved = ctx.framebuffer(color_attachments=[self.texture])

    def begin(self):
        self.fbo.use()
        self.fbo.clear(*BACKGROUND, depth=1.0)

    def resolve(self):
        """Resolve the samples into ``texture``."""
        self.ctx.copy_framebuffer(self._resolved, self.fbo)

    def release(self):
        context.unbind(self.ctx, [self.fbo, self._resolved])
        for obj in (self._resolved, self.texture, self.fbo, self._depth, self._color):
            obj.release()


class _SceneDrawer:
    """Lets ``Offscreen.render`` draw what the window draws (an export frame)."""

    def __init__(self, app):
        self.app = app

    def draw(self, surface, camera, aspect):
        self.app._draw_scene(camera, aspect, highlights=False)


class ViewerApp(context.GPUObjects):
    """The viewer's state and drawing, driven by input events.

    Parameters
    ----------
    ctx : moderngl.Context, current; never created here
    scene : Scene
    size : (width, height) of the framebuffer in pixels
    scale : float, framebuffer pixels per window unit (high-DPI screens: 2)
    options : Options
    pose : (M, 3) float64, optional; the starting cage (``--cage``)
    camera : viewer.camera.Camera, optional; default: framed as ``render --show-cage``
    clock : callable returning seconds (tests pass their own)

    The scene-specific parts (the navigator, the framebuffers, ``_draw_view``, picking,
    the file actions) are methods a 2D mode overrides (``viewer.app2d.ImageApp``); the
    class attributes below are the rest of what differs.
    """

    controls = CONTROLS
    """The help panel's rows: (keys, what they do)."""
    wire_color = WIRE_COLOR
    empty_drag = "orbit"
    """What a left drag starting on no vertex does: "orbit", "pan" or "box"."""
    alt_drag = "orbit"
    """What an Alt+left drag does."""

    def __init__(self, ctx, scene, size, *, scale=1.0, options=None, pose=None, camera=None,
                 clock=time.perf_counter):
        self.ctx = ctx
        self.scene = scene
        self.options = options or Options()
        self.size = (int(size[0]), int(size[1]))
        self.scale = float(scale)
        self.clock = clock
        self.quit = False
        self.screen = None
        self.cursor = np.zeros(2)
        self.messages = []
        self._frame_times = collections.deque(maxlen=FRAME_TIME_WINDOW)
        self.editor = Editor(scene.rest, scene.labels, pose)
        self.navigator = self._make_navigator(camera)
        self.sequence = anim.PoseSequence()
        self.playback = anim.Playback()
        self._drag = None
        self._box_armed = False
        self._shown = None
        self._depth_cache = None
        self._field_key = self._field = None
        self._objects = []
        try:
            self._create()
        except BaseException:
            self.release()
            raise
        self._load_keyframes_at_start()

    # ---------------------------------------------------------------------------------
    # GPU objects

    def _make_navigator(self, camera):
        """The camera and its moves; by default framed on what is drawn (``--frame``), the
        model and the cage, seen with ``--up`` up."""
        scene, cage = self.scene, self.editor.cage
        shown = framed_points(self.options.frame, scene.points, cpu_deform(self.weights, cage),
                              scene.rest, cage)
        up = resolve_up(self.options.up, scene.points)
        return Navigator(camera or frame(shown, self.aspect, **view_for(up)), shown)

    def _make_targets(self, size):
        """(Re)make the framebuffers that follow the window's size."""
        for name, make in (("target", lambda: SceneTarget(self.ctx, size, self.options.samples)),
                           ("probe", lambda: DepthProbe(self.ctx, size))):
            old = self.__dict__.get(name)
            setattr(self, name, make())
            if old is not None:
                old.release()
        self._depth_cache = None

    def _create(self):
        ctx, scene = self.ctx, self.scene
        self.deformers = [self._keep(Deformer(ctx, w, scene.faces, path=self.options.path,
                                              memory_limit=self.options.memory_limit))
                          for w in scene.weights]
        self.renderer = self._keep(Renderer(ctx))
        self.overlay = self._keep(Overlay(ctx, self.scale))
        self.cage_overlay = self._keep(CageOverlay(ctx, self.editor.cage, scene.cage_faces))
        self._points_program = self._keep(shaders.create_program(ctx, "lines.vert", "lines.frag"))
        self._wire_program = self._keep(shaders.create_program(ctx, "wire.vert", "lines.frag"))
        faces = scene.faces
        edges = np.unique(np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)
        self._wire_edges = self._keep(ctx.buffer(edges.astype(np.int32)))
        self._n_wire_corners = edges.size
        self._selection_buffer = self._keep(
            ctx.buffer(reserve=4 * self.editor.n_vertices))
        self._make_targets(self.size)

    def release(self):
        """Free every GPU object. Safe to call twice."""
        for name in ("target", "probe"):
            obj = self.__dict__.pop(name, None)
            if obj is not None:
                obj.release()
        if self._field is not None:
            self._field.release()
            self._field = None
        super().release()

    # ---------------------------------------------------------------------------------
    # state the handlers read

    @property
    def aspect(self):
        return self.size[0] / self.size[1]

    @property
    def camera(self):
        return self.navigator.camera

    @property
    def deformer(self):
        return self.deformers[self.editor.method]

    @property
    def weights(self):
        return self.scene.weights[self.editor.method]

    def viewport(self):
        return Viewport(self.camera, self.size)

    @property
    def frame_seconds(self):
        """Median wall time of the last frames, drawing finished (NaN before the first)."""
        return float(np.median(self._frame_times)) if self._frame_times else float("nan")

    @property
    def busy(self):
        """True while something moves without input (playback, a drag, a transform)."""
        return (self.playback.playing or self._drag is not None
                or self.editor.transform is not None)

    def displayed_cage(self):
        """The cage on screen: the playback pose while playing, else the edited cage."""
        pose = self.playback.pose(self.sequence, self.clock())
        return self.editor.cage if pose is None else pose

    def _sync(self):
        """Hand the displayed cage to the active deformer when it or the method changed;
        the deformer itself re-evaluates only if the cage differs (its dirty flag)."""
        cage = self.displayed_cage()
        key = (self.editor.method, self.editor.version, self.playback.playing,
               cage.tobytes() if self.playback.playing else None)
        if key != self._shown:
            self.deformer.set_cage(cage)
            self.cage_overlay.set_vertices(cage)
            self._shown = key
        return cage

    # ---------------------------------------------------------------------------------
    # messages

    def say(self, text):
        print(text, file=sys.stderr)
        self.messages.append((text, self.clock(), False))
        del self.messages[:-4]

    def fail(self, text):
        print(f"error: {text}", file=sys.stderr)
        self.messages.append((f"error: {text}", self.clock(), True))
        del self.messages[:-4]

    def recent_messages(self):
        now = self.clock()
        return [(text, error) for text, t, error in self.messages if now - t < MESSAGE_SECONDS]

    # ---------------------------------------------------------------------------------
    # drawing

    def draw(self, screen):
        """Draw a frame into ``screen`` (a framebuffer of ``size``): scene, then overlay."""
        start = time.perf_counter()
        self.screen = screen
        self._sync()
        self._draw_view(screen)
        self._draw_overlay()
        # waiting for the GPU makes the reported time the frame's, not just its commands'
        self.ctx.finish()
        self._frame_times.append(time.perf_counter() - start)

    def _draw_view(self, screen):
        """The scene into ``screen``, bound on return: drawn multisampled, then copied."""
        self.target.begin()
        self._draw_scene(self.camera, self.aspect, highlights=True)
        self.target.resolve()
        screen.viewport = (0, 0, *self.size)
        screen.use()
        self.overlay.copy(self.target.texture, self.size)

    def _draw_scene(self, camera, aspect, highlights):
        view = self.editor.view
        field = self._influence_field() if view.influence else None
        full_cage = self.cage_overlay if view.show_cage and view.cage_edges else None
        self.renderer.draw(self.deformer, camera, aspect, field=field, cage=full_cage)
        matrices = (camera.view_matrix(), camera.projection_matrix(aspect))
        if view.model_wireframe:
            self._draw_wireframe(*matrices)
        if view.show_cage and (not view.cage_edges or (highlights and view.xray)):
            self._draw_cage_points(*matrices, depth_test=not view.xray)
        if view.show_cage and highlights and self.editor.selected.any():
            self._draw_selection(*matrices, depth_test=not view.xray)

    def _set_matrices(self, program, view, projection):
        program["u_view"].write(gl_bytes(view))
        program["u_projection"].write(gl_bytes(projection))

    def _wireframe(self):
        """(index buffer, corner count) of the edges of the deformed points' triangles."""
        return self._wire_edges, self._n_wire_corners

    def _draw_wireframe(self, view, projection):
        ctx, prog = self.ctx, self._wire_program
        self._set_matrices(prog, view, projection)
        prog["u_depth_bias"] = WIRE_DEPTH_BIAS
        prog["u_color"] = self.wire_color
        edges, corners = self._wireframe()
        vao = ctx.vertex_array(prog, [(self.deformer.position_buffer, "4f", "in_position")],
                               index_buffer=edges, index_element_size=4)
        ctx.enable(ctx.DEPTH_TEST | ctx.BLEND)
        ctx.blend_func = ctx.SRC_ALPHA, ctx.ONE_MINUS_SRC_ALPHA
        try:
            vao.render(ctx.LINES, vertices=corners)
        finally:
            ctx.disable(ctx.BLEND)
            vao.release()

    def _draw_points(self, view, projection, indices, color, size, depth_test):
        ctx, prog = self.ctx, self._points_program
        self._set_matrices(prog, view, projection)
        prog["u_color"] = color
        self._selection_buffer.write(np.ascontiguousarray(indices, dtype=np.int32))
        vao = ctx.vertex_array(prog, [(self.cage_overlay.vertex_buffer, "3f", "in_position")],
                               index_buffer=self._selection_buffer, index_element_size=4)
        if depth_test:
            ctx.enable(ctx.DEPTH_TEST)
        else:
            ctx.disable(ctx.DEPTH_TEST)
        ctx.point_size = size
        try:
            vao.render(ctx.POINTS, vertices=len(indices))
        finally:
            ctx.enable(ctx.DEPTH_TEST)
            vao.release()

    def _draw_cage_points(self, view, projection, depth_test):
        color = CAGE_POINT_COLOR if depth_test else XRAY_POINT_COLOR
        self._draw_points(view, projection, np.arange(self.editor.n_vertices), color,
                          CAGE_POINT_SIZE * self.scale, depth_test)

    def _draw_selection(self, view, projection, depth_test):
        editor = self.editor
        size = SELECTED_POINT_SIZE * self.scale
        self._draw_points(view, projection, editor.selection, SELECTED_COLOR, size, depth_test)
        if editor.active is not None and editor.selected[editor.active]:
            self._draw_points(view, projection, [editor.active], ACTIVE_COLOR, size, depth_test)

    def _influence_field(self):
        editor = self.editor
        if editor.active is None:
            return None
        key = (editor.method, editor.active)
        if key != self._field_key:
            if self._field is not None:
                self._field.release()
            self._field = ValueField(self.ctx, colormap.weight_values(self.weights,
                                                                      editor.active))
            self._field_key = key
        return self._field

    def _draw_overlay(self):
        view = self.editor.view
        self.overlay.begin()
        if view.overlay:
            self.overlay.panel("status", self.status_lines(), self.size)
        if view.help:
            lines = ["Controls"] + [f"{keys}\t{what}" for keys, what in self.controls]
            self.overlay.panel("help", lines, self.size, corner="top-right")
        messages = self.recent_messages()
        if messages:
            self.overlay.panel("messages", [t for t, _ in messages], self.size,
                               corner="bottom-left",
                               colors=[ERROR_COLOR if e else MESSAGE_COLOR for _, e in messages])
        field = self._influence_field() if view.influence else None
        if field is not None:
            self.overlay.legend(f"weight of cage vertex {self.editor.active} "
                                f"({self.scene.labels[self.editor.method]})",
                                field.value_scale, self.renderer.colormap_texture, self.size)
        if self._drag is not None and self._drag["kind"] == "box":
            self.overlay.rectangle(self._drag["start"], self.cursor, self.size,
                                   width=max(1.0, self.scale))

    def status_lines(self):
        """The lines of the status overlay."""
        e, scene, d = self.editor, self.scene, self.deformer
        lines = [
            f"{scene.labels[e.method]}  (method {e.method + 1}/{len(scene.labels)}, M switches)"
            f"  {scene.weights_paths[e.method].name}",
            self._counts_line(),
            f"frame {_ms(self.frame_seconds)};  deformation {_ms(d.last_update_s)} "
            f"({d.path} path)",
        ]
        if e.transform is not None:
            lines.append(e.transform.describe() + "   Enter/click: confirm, Esc: cancel")
        elif self.playback.playing:
            t = (self.clock() - self.playback.start) % max(self.sequence.duration, 1e-9)
            lines.append(f"playing {t:.1f} / {self.sequence.duration:.1f} s  (Space stops)")
        elif self._box_armed:
            lines.append("box select: drag a rectangle (Esc: cancel)")
        extras = []
        if len(self.sequence):
            extras.append(f"{len(self.sequence)} keyframes")
        if e.view.xray:
            extras.append("x-ray")
        lines.append("  ".join(extras + ["H: help"]))
        return lines

    def _counts_line(self):
        e, scene = self.editor, self.scene
        return (f"model {len(scene.points):,} points, {len(scene.faces):,} triangles;  cage "
                f"{e.n_vertices} vertices, {int(e.selected.sum())} selected")

    def title(self):
        """The window title: model, method and frame time."""
        return (f"cagedeform - {self.scene.model_path.name} - "
                f"{self.scene.labels[self.editor.method]} - frame {_ms(self.frame_seconds)}")

    # ---------------------------------------------------------------------------------
    # picking

    def _depth_image(self):
        key = (self.camera.to_json(), self.camera.near, self.camera.far, self._shown,
               self.size)
        if self._depth_cache is None or self._depth_cache[0] != key:
            self._depth_cache = (key, self.probe.read(self.renderer, self.deformer, self.camera))
        return self._depth_cache[1]

    def _visible(self, viewport, cage):
        if self.editor.view.xray:
            return None
        return visible_mask(viewport, cage, self._depth_image())

    def pick(self, cursor):
        """The cage vertex under ``cursor`` (framebuffer pixels), hidden ones excepted."""
        cage = self._sync()
        viewport = self.viewport()
        pixels, _, eye_depth = viewport.project_depth(cage)
        hit = pick_nearest(pixels, cursor, PICK_RADIUS * self.scale,
                           self._visible(viewport, cage), eye_depth)
        if hit.is_hit:
            hit.position = cage[hit.index].copy()
        return hit

    # ---------------------------------------------------------------------------------
    # input: mouse

    def _stop_playback(self):
        if self.playback.playing:
            self.playback.stop()
            self.say("playback stopped")

    @guarded
    def on_mouse_button(self, button, action, mods):
        """A glfw mouse button event at the last cursor position."""
        e = self.editor
        shift, ctrl, alt = (bool(mods & m) for m in (glfw.MOD_SHIFT, glfw.MOD_CONTROL,
                                                     glfw.MOD_ALT))
        cursor = self.cursor.copy()
        if action == glfw.PRESS:
            if e.transform is not None and not e.transform.implicit:
                if button == glfw.MOUSE_BUTTON_LEFT:
                    e.confirm()
                elif button == glfw.MOUSE_BUTTON_RIGHT:
                    e.cancel()
                return
            if button == glfw.MOUSE_BUTTON_RIGHT:
                if e.transform is not None:
                    e.cancel()
                    self._drag = None
                self._box_armed = False
                return
            if button == glfw.MOUSE_BUTTON_MIDDLE:
                self._drag = {"kind": "pan", "start": cursor, "last": cursor, "moved": False}
                return
            if button != glfw.MOUSE_BUTTON_LEFT:
                return
            drag = {"start": cursor, "last": cursor, "moved": False, "shift": shift}
            if self._box_armed or ctrl:
                drag["kind"] = "box"
            elif alt:
                drag["kind"] = self.alt_drag
            else:
                hit = self.pick(cursor)
                if not hit.is_hit:
                    drag["kind"] = self.empty_drag
                    drag["click_clears"] = not shift
                else:
                    self._stop_playback()
                    drag.update(kind="vertex", index=hit.index)
                    if shift:
                        e.toggle(hit.index)
                    elif not e.selected[hit.index]:
                        e.select([hit.index])
                    else:
                        e.active = hit.index
                    drag["many"] = int(e.selected.sum()) > 1
            self._drag = drag
            return
        if action != glfw.RELEASE or self._drag is None:
            return
        drag, self._drag = self._drag, None
        if drag["kind"] == "box" and button == glfw.MOUSE_BUTTON_LEFT:
            self._box_armed = False
            cage = self._sync()
            viewport = self.viewport()
            inside = in_box(viewport.project(cage), drag["start"], cursor,
                            self._visible(viewport, cage))
            e.select(inside, extend=drag["shift"])
        elif drag["kind"] == "vertex" and button == glfw.MOUSE_BUTTON_LEFT:
            if e.transform is not None and e.transform.implicit:
                e.confirm()
            elif not drag["moved"] and not drag["shift"] and drag["many"]:
                e.select([drag["index"]])
        elif drag["kind"] == "orbit" and not drag["moved"] and drag.get("click_clears"):
            e.deselect_all()

    @guarded
    def on_cursor(self, x, y):
        """The cursor moved to ``(x, y)`` framebuffer pixels."""
        cursor = np.array([x, y], dtype=np.float64)
        self.cursor = cursor
        e, drag = self.editor, self._drag
        if e.transform is not None and not e.transform.implicit:
            e.update(cursor, self.viewport())
            return
        if drag is None:
            return
        if np.hypot(*(cursor - drag["start"])) > DRAG_PIXELS * self.scale:
            drag["moved"] = True
        dx, dy = cursor - drag["last"]
        if drag["kind"] == "orbit":
            self.navigator.orbit(dx, dy)
        elif drag["kind"] == "pan":
            self._pan(dx, dy)
        elif drag["kind"] == "vertex" and drag["moved"]:
            if e.transform is None:
                e.begin("grab", drag["start"], self.viewport(), implicit=True)
            e.update(cursor, self.viewport())
        drag["last"] = cursor

    def _pan(self, dx, dy):
        self.navigator.pan(dx, dy, self.size[1])

    @guarded
    def on_scroll(self, dx, dy):
        self.navigator.zoom(dy)

    @guarded
    def on_resize(self, width, height):
        """The framebuffer is now ``width`` x ``height`` pixels."""
        size = (int(width), int(height))
        if min(size) < 1 or size == self.size:
            return  # minimised, or nothing changed
        self.size = size
        self._make_targets(size)

    # ---------------------------------------------------------------------------------
    # input: keys

    @guarded
    def on_key(self, key, action, mods):
        """A glfw key event."""
        if action not in (glfw.PRESS, glfw.REPEAT):
            return
        shift, ctrl, alt = (bool(mods & m) for m in (glfw.MOD_SHIFT, glfw.MOD_CONTROL,
                                                     glfw.MOD_ALT))
        e = self.editor
        if e.transform is not None:
            self._transform_key(key, action)
            return
        if action == glfw.REPEAT and key not in NAVIGATION_KEYS:
            return
        if ctrl:
            self._ctrl_key(key, shift)
            return
        if alt:
            if key == glfw.KEY_Z:
                e.view.xray = not e.view.xray
                self.say(f"x-ray {'on: hidden vertices can be picked' if e.view.xray else 'off'}")
            return
        if self._navigation_key(key, shift):
            return
        if key in (glfw.KEY_G, glfw.KEY_R, glfw.KEY_S):
            self._stop_playback()
            kind = {glfw.KEY_G: "grab", glfw.KEY_R: "rotate", glfw.KEY_S: "scale"}[key]
            e.begin(kind, self.cursor, self.viewport())
        elif key == glfw.KEY_A:
            e.toggle_all()
        elif key == glfw.KEY_B:
            self._box_armed = True
        elif key == glfw.KEY_ESCAPE:
            self._box_armed = False
            self._stop_playback()
        elif key == glfw.KEY_C:
            if shift:
                e.view.cage_edges = not e.view.cage_edges
            else:
                e.view.show_cage = not e.view.show_cage
        elif key == glfw.KEY_W:
            e.view.model_wireframe = not e.view.model_wireframe
        elif key == glfw.KEY_V:
            e.view.influence = not e.view.influence
            if e.view.influence and e.active is None:
                self.say("influence: select a cage vertex to see its weights")
        elif key in (glfw.KEY_H, glfw.KEY_F1):
            e.view.help = not e.view.help
        elif key == glfw.KEY_I:
            e.view.overlay = not e.view.overlay
        elif key == glfw.KEY_M:
            e.next_method(-1 if shift else 1)
            self.say(f"method: {self.scene.labels[e.method]}")
        elif glfw.KEY_1 <= key <= glfw.KEY_9:
            e.set_method(key - glfw.KEY_1)
            self.say(f"method: {self.scene.labels[e.method]}")
        elif key == glfw.KEY_L:
            self._stop_playback()
            self.load_pose()
        elif key in (glfw.KEY_P, glfw.KEY_F12):
            self.screenshot()
        elif key == glfw.KEY_K:
            if shift:
                if self.sequence.remove_last():
                    self.say(f"keyframe dropped; {len(self.sequence)} left")
            else:
                self.sequence.add(e.cage)
                self.say(f"keyframe {len(self.sequence)} at {self.sequence.times[-1]:.1f} s")
        elif key == glfw.KEY_SPACE:
            self.toggle_playback()
        elif key == glfw.KEY_E:
            self.export_sequence()

    def _transform_key(self, key, action):
        e = self.editor
        if action == glfw.REPEAT and key != glfw.KEY_BACKSPACE:
            return
        text = TYPED_KEYS.get(key)
        if key in (glfw.KEY_X, glfw.KEY_Y, glfw.KEY_Z):
            e.set_axis(key - glfw.KEY_X, self.viewport())
        elif text is not None:
            e.type_text(text, self.viewport())
        elif key in (glfw.KEY_ENTER, glfw.KEY_KP_ENTER):
            e.confirm()
            self._drag = None
        elif key == glfw.KEY_ESCAPE:
            e.cancel()
            self._drag = None
        elif key in (glfw.KEY_G, glfw.KEY_R, glfw.KEY_S) and not e.transform.implicit:
            kind = {glfw.KEY_G: "grab", glfw.KEY_R: "rotate", glfw.KEY_S: "scale"}[key]
            start = e.transform.start
            e.cancel()
            e.begin(kind, start, self.viewport())
            e.update(self.cursor, self.viewport())

    def _ctrl_key(self, key, shift):
        e = self.editor
        if key in (glfw.KEY_Z, glfw.KEY_Y, glfw.KEY_R):
            self._stop_playback()
        if (key == glfw.KEY_Z and shift) or key == glfw.KEY_Y:
            if not e.redo():
                self.say("nothing to redo")
        elif key == glfw.KEY_Z:
            if not e.undo():
                self.say("nothing to undo")
        elif key == glfw.KEY_R:
            if e.reset():
                self.say("cage reset to the rest pose (Ctrl+Z undoes)")
        elif key == glfw.KEY_S:
            self.save()
        elif key == glfw.KEY_K:
            self.save_keyframes()
        elif key == glfw.KEY_Q:
            self.quit = True

    def _navigation_key(self, key, shift):
        nav = self.navigator
        if key in ARROW_KEYS:
            dx, dy = ARROW_KEYS[key]
            if shift:
                nav.pan(dx * KEY_PAN_PIXELS * self.scale, dy * KEY_PAN_PIXELS * self.scale,
                        self.size[1])
            else:
                nav.turn(-dx * KEY_ORBIT_RADIANS, dy * KEY_ORBIT_RADIANS)
        elif key in ZOOM_IN_KEYS:
            nav.zoom(1)
        elif key in ZOOM_OUT_KEYS:
            nav.zoom(-1)
        elif key in (glfw.KEY_F, glfw.KEY_HOME):
            self.frame_all()
        else:
            return False
        return True

    def frame_all(self):
        """Fit the deformed model and, when shown, the cage into the view."""
        cage = self._sync()
        points = framed_points("deformed", None, self.deformer.positions(),
                               cage=cage if self.editor.view.show_cage else None)
        self.navigator.frame_all(points, self.aspect)

    # ---------------------------------------------------------------------------------
    # files

    @property
    def out_dir(self):
        return Path(self.options.out_dir) if self.options.out_dir else Path.cwd()

    @property
    def stem(self):
        return self.scene.model_path.stem

    def _method_tag(self):
        """The method's name in output file names (the weights file's where two share it)."""
        methods = [w.method for w in self.scene.weights]
        return self.weights.method if methods.count(self.weights.method) == 1 else (
            self.scene.weights_paths[self.editor.method].stem)

    def output_paths(self):
        """Where Ctrl+S writes: ``{"model": ..., "cage": ...}``."""
        tag = self._method_tag()
        fmt = self.options.mesh_format
        return {"model": self.out_dir / f"{self.stem}_deformed_{tag}.{fmt}",
                "cage": self.out_dir / f"{self.stem}_cage_deformed.obj"}

    def save(self):
        """Ctrl+S: the deformed model (CPU reference positions) and the deformed cage."""
        paths = self.output_paths()
        cage = self.editor.cage
        io.save_mesh(paths["cage"], cage, self.scene.cage_faces)
        io.save_mesh(paths["model"], cpu_deform(self.weights, cage), self.scene.faces)
        self.say(f"wrote {paths['model']} and {paths['cage']}")

    def load_pose(self, path=None):
        """L: replace the cage by a cage file's pose (one undo step)."""
        path = Path(path or self.options.pose_file or self.output_paths()["cage"])
        pose = io.load_deformed_cage(path, self.scene.rest, self.scene.raw_to_welded)
        if self.editor.set_pose(pose):
            self.say(f"loaded the cage pose of {path} (Ctrl+Z undoes)")
        else:
            self.say(f"{path}: the cage is already in this pose")

    def read_screen(self, screen):
        """(H, W, 4) uint8 of ``screen`` as drawn last, top row first."""
        pending = self.ctx.error
        if pending != "GL_NO_ERROR":
            raise RuntimeError(f"OpenGL error {pending} while drawing the frame")
        data = screen.read(viewport=(0, 0, *self.size), components=4, alignment=1)
        # moderngl selects GL_COLOR_ATTACHMENT0 as the read buffer even for the default
        # framebuffer, which OpenGL refuses (the back buffer is read all the same); drop
        # that one error so it does not pass for a drawing error later
        self.ctx.error
        image = np.frombuffer(data, np.uint8).reshape(self.size[1], self.size[0], 4)
        return np.ascontiguousarray(image[::-1])

    def screenshot(self, path=None):
        """P: draw a frame and write the window's pixels as a PNG."""
        screen = self.screen if self.screen is not None else self.ctx.detect_framebuffer(0)
        self.draw(screen)
        image = self.read_screen(screen)
        if path is None:
            n = 0
            while (self.out_dir / f"{self.stem}_screenshot_{n:03d}.png").exists():
                n += 1
            path = self.out_dir / f"{self.stem}_screenshot_{n:03d}.png"
        io.save_image(path, image[..., :3])
        self.say(f"wrote {path}")
        return Path(path)

    @property
    def poses_path(self):
        return Path(self.options.poses) if self.options.poses else (
            self.out_dir / f"{self.stem}_poses.npz")

    def _load_keyframes_at_start(self):
        if self.options.poses is None:
            return
        if not self.poses_path.exists():
            self.say(f"{self.poses_path}: not there yet; Ctrl+K writes the keyframes there")
            return
        self.load_keyframes()

    @guarded
    def load_keyframes(self, path=None):
        path = Path(path or self.poses_path)
        self.sequence = anim.PoseSequence.load(path, self.scene.rest)
        self.say(f"loaded {len(self.sequence)} keyframes from {path} (Space plays)")

    def save_keyframes(self, path=None):
        """Ctrl+K: the keyframes as ``.npz`` or ``.json``."""
        path = Path(path or self.poses_path)
        self.sequence.save(path)
        self.say(f"wrote {len(self.sequence)} keyframes to {path}")

    def toggle_playback(self):
        if self.playback.playing:
            self._stop_playback()
            return
        if len(self.sequence) < 2:
            raise InputError("playback needs at least two keyframes: K adds the current pose, "
                             "--poses FILE loads a sequence")
        self.editor.cancel()
        self.playback.play(self.clock())
        self.say(f"playing {len(self.sequence)} keyframes, {self.sequence.duration:.1f} s "
                 "(Space stops)")

    def export_sequence(self, folder=None, gif_path=None):
        """E: render the keyframes' playback into PNG frames and a GIF."""
        folder = Path(folder or self.out_dir / f"{self.stem}_frames")
        gif_path = Path(gif_path or self.out_dir / f"{self.stem}.gif")
        with self._pose_renderer() as render:
            count = anim.export(self.sequence, render, folder, gif_path, self.options.fps)
        self.say(f"wrote {count} frames to {folder}/ and {gif_path}")

    @contextlib.contextmanager
    def _pose_renderer(self):
        """A function drawing one pose into an image as the view shows it (no highlights)."""
        target = Offscreen(self.ctx, self.size, self.options.samples)
        drawer = _SceneDrawer(self)

        def render(pose):
            self.deformer.set_cage(pose)
            self.cage_overlay.set_vertices(pose)
            return target.render(drawer, self.deformer, self.camera)

        try:
            yield render
        finally:
            target.release()
            self._shown = None  # the deformer holds the last exported pose


def _ms(seconds):
    return f"{seconds * 1e3:.1f} ms" if np.isfinite(seconds) else "- ms"


TYPED_KEYS = {**{glfw.KEY_0 + k: str(k) for k in range(10)},
              **{glfw.KEY_KP_0 + k: str(k) for k in range(10)},
              glfw.KEY_PERIOD: ".", glfw.KEY_KP_DECIMAL: ".", glfw.KEY_MINUS: "-",
              glfw.KEY_KP_SUBTRACT: "-", glfw.KEY_BACKSPACE: "\b"}
ARROW_KEYS = {glfw.KEY_LEFT: (-1, 0), glfw.KEY_RIGHT: (1, 0), glfw.KEY_UP: (0, -1),
              glfw.KEY_DOWN: (0, 1)}
"""Arrow keys and their screen directions (x right, y down)."""
ZOOM_IN_KEYS = (glfw.KEY_EQUAL, glfw.KEY_KP_ADD, glfw.KEY_PAGE_UP)
ZOOM_OUT_KEYS = (glfw.KEY_MINUS, glfw.KEY_KP_SUBTRACT, glfw.KEY_PAGE_DOWN)
NAVIGATION_KEYS = {*ARROW_KEYS, *ZOOM_IN_KEYS, *ZOOM_OUT_KEYS}
