"""viewer.actions: the table keys, the help and the panel read."""
import glfw
import pytest

from viewer.actions import ACTIONS, ActionTable, parse_key


def test_key_specs_parse_to_glfw_keys_and_modifiers():
    assert parse_key("Ctrl+Shift+Z") == (glfw.KEY_Z, glfw.MOD_CONTROL | glfw.MOD_SHIFT)
    assert parse_key("F12") == (glfw.KEY_F12, 0)
    assert parse_key("Shift+Left") == (glfw.KEY_LEFT, glfw.MOD_SHIFT)
    assert parse_key("Numpad+") == (glfw.KEY_KP_ADD, 0)
    assert parse_key("-") == (glfw.KEY_MINUS, 0)
    with pytest.raises(ValueError, match="unknown key"):
        parse_key("Ctrl+Nope")


def test_every_action_has_a_key_and_no_key_two_actions():
    table = ActionTable(ACTIONS)
    assert len({a.name for a in ACTIONS}) == len(ACTIONS)
    for action in table.actions:
        assert action.keys, action.name
        for k, spec in enumerate(action.keys):
            assert table.lookup(*parse_key(spec)) == (action, k)
    # lock keys and other modifier bits do not hide a key
    assert table.lookup(glfw.KEY_S, glfw.MOD_CONTROL | glfw.MOD_NUM_LOCK)[0].name == "save"
    assert table.lookup(glfw.KEY_S, glfw.MOD_ALT) is None
    clash = ACTIONS[:1] + [ACTIONS[0].__class__("other", "x", ACTIONS[0].keys, "edit",
                                                 ACTIONS[0].run)]
    with pytest.raises(ValueError, match="bound twice"):
        ActionTable(clash)


def test_labels_and_hidden_actions_of_a_stage():
    table = ActionTable(ACTIONS, {"step": "pan a little"}, hidden={"xray"})
    rows = dict((label, keys) for keys, label in table.help_rows())
    assert rows["pan a little"] == "Left, Right, Up, Down"
    assert "xray" not in {a.name for a in table.shown()}
    assert table.lookup(*parse_key("Alt+Z"))[0].name == "xray"  # still reachable: it explains
    assert [a.name for a in table.shown("file")] == ["save", "load_pose", "screenshot", "quit"]
