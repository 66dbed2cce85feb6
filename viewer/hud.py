"""What the window says over the scene: the status lines, the key help, messages, the box
of a box select, and the window title. Text is drawn by ``viewer.overlay.Overlay``; the
help is the action table's (``viewer.actions``), so it lists exactly the keys that work.
"""
import numpy as np

from .actions import TRANSFORM_CONTROLS
from .overlay import ERROR_COLOR, MESSAGE_COLOR, Overlay


def ms(seconds):
    return f"{seconds * 1e3:.1f} ms" if np.isfinite(seconds) else "- ms"


def status_lines(app):
    """The lines of the status overlay."""
    e, scene, d = app.editor, app.scene, app.deformer
    lines = [
        f"{scene.labels[e.method]}  (method {e.method + 1}/{len(scene.labels)}, M switches)"
        f"  {scene.weights_paths[e.method].name}",
        app.stage.counts_line(),
        f"frame {ms(app.frame_seconds)};  deformation {ms(d.last_update_s)} ({d.path} path)",
    ]
    if e.transform is not None:
        lines.append(e.transform.describe() + "   Enter/click: confirm, Esc: cancel")
    elif app.playback.playing:
        t = (app.clock() - app.playback.start) % max(app.sequence.duration, 1e-9)
        lines.append(f"playing {t:.1f} / {app.sequence.duration:.1f} s  (Space stops)")
    elif app.pointer.box_armed:
        lines.append("box select: drag a rectangle (Esc: cancel)")
    extras = []
    if len(app.sequence):
        extras.append(f"{len(app.sequence)} keyframes")
    if e.view.xray:
        extras.append("x-ray")
    lines.append("  ".join(extras + ["H: help"]))
    return lines


def help_lines(app):
    rows = app.stage.mouse_controls + TRANSFORM_CONTROLS + app.actions.help_rows()
    return ["Controls"] + [f"{keys}\t{what}" for keys, what in rows]


def title(app):
    """The window title: model, method and frame time."""
    return (f"cagedeform - {app.scene.model_path.name} - "
            f"{app.scene.labels[app.editor.method]} - frame {ms(app.frame_seconds)}")


class Hud(Overlay):
    """The overlay panels of an app, drawn into the bound framebuffer."""

    def draw(self, app, size):
        view = app.editor.view
        shown = app.panel.window_rect if view.panel else None  # as drawn the frame before
        self.begin(() if shown is None else [(shown[0], shown[1], shown[2] - shown[0],
                                              shown[3] - shown[1])])
        if view.overlay:
            self.panel("status", status_lines(app), size)
        if view.help and not view.panel:  # with the panel, the help is its Keys section
            self.panel("help", help_lines(app), size, corner="top-right")
        messages = app.recent_messages()
        if messages:
            self.panel("messages", [t for t, _ in messages], size, corner="bottom-left",
                       colors=[ERROR_COLOR if error else MESSAGE_COLOR for _, error in messages])
        legend = app.stage.legend(app.editor.method)
        if legend is not None:
            self.legend(*legend, size)
        drag = app.pointer.drag
        if drag is not None and drag["kind"] == "box":
            self.rectangle(drag["start"], app.pointer.cursor, size, width=max(1.0, self.scale))
