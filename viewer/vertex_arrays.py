"""Vertex arrays made once per (program, buffers) and kept, instead of one per draw.

A pass asks ``VertexArrays.get`` for the vertex array of its program and buffers every
time it draws; the first call makes it, later ones return it. The cache holds the
program and buffers it was made from, so their ids cannot be reused by other objects
while an entry lives; an entry whose program or buffer was released meanwhile is
replaced (and dropped from the cache when any new array is made).
"""
from . import context


class VertexArrays(context.Releasable):
    """The vertex arrays of one owner (a renderer, a stage), released with it.

    Parameters
    ----------
    ctx : moderngl.Context
    """

    def __init__(self, ctx):
        self.ctx = ctx
        self._cache = {}  # key -> (vertex array, the objects it reads)

    def get(self, program, content, index_buffer=None):
        """The vertex array of ``program`` reading ``content`` (moderngl's list of
        ``(buffer, format, *attributes)``) and ``index_buffer`` (int32), made on first use."""
        key = (id(program), tuple((id(c[0]), *c[1:]) for c in content), id(index_buffer))
        entry = self._cache.get(key)
        if entry is not None and all(context.is_live(obj) for obj in entry[1]):
            return entry[0]
        self._prune()
        vao = self.ctx.vertex_array(program, list(content), index_buffer=index_buffer,
                                    index_element_size=4)
        sources = [program, *(c[0] for c in content)]
        if index_buffer is not None:
            sources.append(index_buffer)
        self._cache[key] = (vao, sources)
        return vao

    def _prune(self):
        """Release the arrays whose program or buffers are gone."""
        for key, (vao, sources) in list(self._cache.items()):
            if not all(context.is_live(obj) for obj in sources):
                vao.release()
                del self._cache[key]

    def __len__(self):
        return len(self._cache)

    def release(self):
        while self._cache:
            self._cache.popitem()[1][0].release()
