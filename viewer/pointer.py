"""The mouse in the viewer window: clicks pick, drags orbit, pan, box-select or move.

``Pointer`` turns glfw mouse events (positions in framebuffer pixels) into the app's
edits and view moves; which drag a press starts depends on what lies under the cursor,
the modifiers and the stage (``empty_drag``, ``alt_drag``).
"""
import glfw
import numpy as np

DRAG_PIXELS = 3.0
"""Mouse motion (framebuffer pixels, at scale 1) that turns a click into a drag."""


class Pointer:
    """The cursor and the drag in progress of one app.

    Parameters
    ----------
    app : viewer.app.App

    Attributes
    ----------
    cursor : (2,) float64, the last position (framebuffer pixels)
    drag : dict or None; "kind" is "orbit", "pan", "box" or "vertex"
    box_armed : bool, B was pressed: the next left drag box-selects
    """

    def __init__(self, app):
        self.app = app
        self.cursor = np.zeros(2)
        self.drag = None
        self.box_armed = False

    def button(self, button, action, mods):
        app, e = self.app, self.app.editor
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
                    self.drag = None
                self.box_armed = False
                return
            if button == glfw.MOUSE_BUTTON_MIDDLE:
                self.drag = {"kind": "pan", "start": cursor, "last": cursor, "moved": False}
                return
            if button != glfw.MOUSE_BUTTON_LEFT:
                return
            drag = {"start": cursor, "last": cursor, "moved": False, "shift": shift}
            if self.box_armed or ctrl:
                drag["kind"] = "box"
            elif alt:
                drag["kind"] = app.stage.alt_drag
            else:
                hit = app.pick(cursor)
                if not hit.is_hit:
                    drag["kind"] = app.stage.empty_drag
                    drag["click_clears"] = not shift
                else:
                    app.stop_playback()
                    drag.update(kind="vertex", index=hit.index)
                    if shift:
                        e.toggle(hit.index)
                    elif not e.selected[hit.index]:
                        e.select([hit.index])
                    else:
                        e.active = hit.index
                    drag["many"] = int(e.selected.sum()) > 1
            self.drag = drag
            return
        if action != glfw.RELEASE or self.drag is None:
            return
        drag, self.drag = self.drag, None
        if drag["kind"] == "box" and button == glfw.MOUSE_BUTTON_LEFT:
            self.box_armed = False
            e.select(app.box(drag["start"], cursor), extend=drag["shift"])
        elif drag["kind"] == "vertex" and button == glfw.MOUSE_BUTTON_LEFT:
            if e.transform is not None and e.transform.implicit:
                e.confirm()
            elif not drag["moved"] and not drag["shift"] and drag["many"]:
                e.select([drag["index"]])
        elif drag["kind"] == "orbit" and not drag["moved"] and drag.get("click_clears"):
            e.deselect_all()

    def move(self, x, y):
        app, e = self.app, self.app.editor
        cursor = np.array([x, y], dtype=np.float64)
        self.cursor = cursor
        drag = self.drag
        if e.transform is not None and not e.transform.implicit:
            e.update(cursor, app.view_frame())
            return
        if drag is None:
            return
        if np.hypot(*(cursor - drag["start"])) > DRAG_PIXELS * app.scale:
            drag["moved"] = True
        dx, dy = cursor - drag["last"]
        if drag["kind"] == "orbit":
            app.stage.orbit(dx, dy)
        elif drag["kind"] == "pan":
            app.stage.pan(dx, dy)
        elif drag["kind"] == "vertex" and drag["moved"]:
            if e.transform is None:
                e.begin("grab", drag["start"], app.view_frame(), implicit=True)
            e.update(cursor, app.view_frame())
        drag["last"] = cursor
