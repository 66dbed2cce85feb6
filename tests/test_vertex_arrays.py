"""viewer.vertex_arrays: vertex arrays made once and kept, dropped with their buffers."""
import numpy as np
import pytest

from viewer import shaders
from viewer.vertex_arrays import VertexArrays


@pytest.mark.gl
def test_the_same_inputs_give_the_same_array_until_a_buffer_goes(gl_ctx):
    prog = shaders.create_program(gl_ctx, "lines.vert", "lines.frag")
    a = gl_ctx.buffer(np.zeros((4, 3), np.float32))
    b = gl_ctx.buffer(np.zeros((4, 3), np.float32))
    index = gl_ctx.buffer(np.arange(4, dtype=np.int32))
    arrays = VertexArrays(gl_ctx)
    try:
        first = arrays.get(prog, [(a, "3f", "in_position")])
        assert arrays.get(prog, [(a, "3f", "in_position")]) is first
        indexed = arrays.get(prog, [(a, "3f", "in_position")], index)
        other = arrays.get(prog, [(b, "3f", "in_position")])
        assert len({id(first), id(indexed), id(other)}) == 3 and len(arrays) == 3
        b.release()
        again = arrays.get(prog, [(a, "3f", "in_position")])  # no new array for a
        assert again is first and len(arrays) == 3
        arrays.get(prog, [(a, "3f", "in_position")], None)
        c = gl_ctx.buffer(np.zeros((4, 3), np.float32))
        arrays.get(prog, [(c, "3f", "in_position")])  # making one drops b's
        assert len(arrays) == 3
        c.release()
    finally:
        arrays.release()
        arrays.release()
        for obj in (index, a, prog):
            obj.release()
    assert len(arrays) == 0
