"""Mesh files read and written exactly: OBJ, OFF and PLY by this module, the rest by trimesh.

The readers keep every vertex of the file in file order (an OBJ vertex no face uses, or one
that a UV seam would split elsewhere, stays one point), honour the counts a header declares
and check every line's columns, so a truncated or malformed file is refused instead of read
short. Writers keep float64: OBJ and OFF with 17 significant digits, PLY as binary doubles.
Other formats (STL, glTF, ...) go through trimesh, imported only when one is read.
"""
import re

import numpy as np

from .errors import InputError

OWN_SUFFIXES = {".obj", ".off", ".ply"}
WRITE_SUFFIXES = {".obj", ".off", ".ply", ".stl"}

# PLY scalar types and their numpy codes (the sizes are the PLY specification's)
_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
_INDEX = re.compile(r"^\+?\d+$")


def read_mesh(path):
    """Read a mesh file; the format comes from the suffix.

    Returns
    -------
    vertices : (N, 3) float64, every vertex of the file in file order
    faces : (F, 3) int64, polygons fan-triangulated; indices checked in range
    """
    suffix = path.suffix.lower()
    if suffix == ".obj":
        vertices, faces = _read_obj(path, _text(path))
    elif suffix == ".off":
        vertices, faces = _read_off(path, _text(path))
    elif suffix == ".ply":
        vertices, faces = _read_ply(path, path.read_bytes())
    else:
        vertices, faces = _read_other(path)
    if faces.size and (faces.min() < 0 or faces.max() >= len(vertices)):
        bad = int(np.flatnonzero((faces < 0).any(1) | (faces >= len(vertices)).any(1))[0])
        raise InputError(f"{path}: face {bad} refers to a vertex that does not exist (the file "
                         f"has {len(vertices)} vertices); fix the file")
    return vertices, faces


def write_mesh(path, vertices, faces):
    """The bytes of a mesh file for ``path``'s suffix (.obj, .off, .ply, .stl).

    Parameters
    ----------
    vertices : (N, 3) float64
    faces : (F, 3) int

    Returns
    -------
    bytes
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    suffix = path.suffix.lower()
    if suffix == ".obj":
        return (_rows("v", vertices) + _rows("f", faces + 1)).encode()
    if suffix == ".off":
        head = f"OFF\n{len(vertices)} {len(faces)} 0\n"
        tri = np.concatenate([np.full((len(faces), 1), 3), faces], axis=1)
        return (head + _rows(None, vertices) + _rows(None, tri)).encode()
    if suffix == ".ply":
        return _ply_bytes(vertices, faces)
    if suffix == ".stl":
        import trimesh

        mesh = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
        return trimesh.exchange.stl.export_stl(mesh)
    raise InputError(f"{path}: unknown mesh format; use .obj, .ply, .off or .stl")


# ------------------------------------------------------------------------------- reading


def _text(path):
    """The file as text: BOMs removed, UTF-16 decoded; anything else read byte for byte,
    since only the ASCII numbers and keywords matter."""
    data = path.read_bytes()
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    elif data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        try:
            return data.decode("utf-16")
        except UnicodeDecodeError:
            raise InputError(f"{path}: starts as UTF-16 but is not valid UTF-16; save it as "
                             "UTF-8 or ASCII") from None
    return data.decode("latin-1")


def _floats(path, what, tokens, line_no):
    try:
        return [float(t) for t in tokens]
    except ValueError:
        raise InputError(f"{path}: line {line_no}: {what} must be numbers, got "
                         f"{' '.join(tokens)[:60]!r}") from None


def _fan(poly):
    """Fan triangles of one polygon (k >= 3 indices) as a list of triples."""
    return [(poly[0], poly[i], poly[i + 1]) for i in range(1, len(poly) - 1)]


_SLASHED = re.compile(r"/[^ ]*")



def _read_obj(path, text):
    """Vertices and faces of an OBJ: ``v`` lines (the first three numbers), ``f`` lines
    (the vertex number before any ``/``, negative ones counting back); the rest ignored."""
    fast = _read_obj_fast(text)
    if fast is not None:
        return fast
    v_lines, f_lines, f_seen, f_no = [], [], [], []
    for line_no, line in enumerate(text.splitlines(), 1):
        head = line[:2]
        if head != "v " and head != "f ":
            tokens = line.split("#", 1)[0].split()
            if not tokens or tokens[0] not in ("v", "f"):
                continue
            head, line = tokens[0] + " ", " ".join(tokens)
        if head == "v ":
            v_lines.append(line)
        else:
            f_lines.append(line)
            f_seen.append(len(v_lines))
            f_no.append(line_no)
    return _obj_vertices(path, v_lines), _obj_faces(path, f_lines, f_seen, f_no, len(v_lines))


def _read_obj_fast(text):
    """The common OBJ (``v x y z`` lines, triangle ``f`` lines with positive numbers, no
    comments after data) parsed in bulk; None for anything else, which the line-by-line
    reader handles and explains."""
    # a tab after the keyword or an indented line: read line by line
    if any(mark in text for mark in ("v\t", "f\t", "\n ", "\n\t")) or text[:1] in " \t":
        return None
    lines = text.splitlines()
    v_lines = [line for line in lines if line[:2] == "v "]
    f_lines = [line for line in lines if line[:2] == "f "]
    numbers = " ".join(v_lines)
    entries = " ".join(f_lines)
    if any(c in entries for c in "#-.") or "#" in numbers:
        return None
    if "/" in entries:
        entries = _SLASHED.sub("", entries)
    tokens = entries.split()
    # all triangles: every fourth token is an "f", and no other
    if len(tokens) != 4 * len(f_lines) or tokens[::4].count("f") != tokens.count("f"):
        return None
    try:
        vertices = np.fromstring(numbers.replace("v ", " "), sep=" ")
        idx = np.fromstring(entries.replace("f ", " "), dtype=np.int64, sep=" ")
    except ValueError:  # a token that is not a number
        return None
    if vertices.size != 3 * len(v_lines) or idx.size != 3 * len(f_lines):
        return None
    if idx.size and (idx.min() < 1 or idx.max() > len(v_lines)):
        return None
    return vertices.reshape(-1, 3), idx.reshape(-1, 3) - 1


def _obj_vertices(path, lines):
    rows = [line.split("#", 1)[0].split()[1:4] for line in lines]
    short = next((k for k, row in enumerate(rows) if len(row) < 3), None)
    if short is not None:
        raise InputError(f"{path}: vertex {short}: a vertex needs 3 coordinates `v x y z`, got "
                         f"{len(rows[short])}")
    try:
        return np.array(rows, dtype=np.float64).reshape(-1, 3)
    except ValueError:
        bad = next(k for k, row in enumerate(rows) if not _all_float(row))
        raise InputError(f"{path}: vertex {bad}: coordinates must be numbers, got "
                         f"{' '.join(rows[bad])!r}") from None


def _all_float(row):
    try:
        [float(t) for t in row]
        return True
    except ValueError:
        return False


def _obj_faces(path, lines, seen, line_nos, n):
    """(F, 3) int64 fan triangles of the ``f`` lines, in file order."""
    rows = []
    for line in lines:
        tokens = line.split("#", 1)[0].split()[1:]
        if "/" in line:
            tokens = [t.split("/", 1)[0] for t in tokens]
        rows.append(tokens)
    if not rows:
        return np.zeros((0, 3), np.int64)
    lengths = np.array([len(r) for r in rows])
    seen = np.asarray(seen, np.int64)
    if lengths.min() < 3:
        k = int(np.argmin(lengths))
        raise InputError(f"{path}: line {line_nos[k]}: a face needs at least 3 vertices")
    tris, keys = [], []
    for k in np.unique(lengths):
        sel = np.flatnonzero(lengths == k)
        try:
            idx = np.array([rows[i] for i in sel], dtype=np.int64)
        except (ValueError, OverflowError):
            bad = next(i for i in sel if not all(_is_int(t) for t in rows[i]))
            raise InputError(f"{path}: line {line_nos[bad]}: face entry "
                             f"{next(t for t in rows[bad] if not _is_int(t))!r} is not a "
                             "vertex number") from None
        # OBJ numbers vertices from 1; negative numbers count back from the last one read
        before = seen[sel][:, None]
        wrong = (idx == 0) | (idx > n) | (idx < -before)
        if wrong.any():
            r, c = np.argwhere(wrong)[0]
            raise InputError(f"{path}: line {line_nos[sel[r]]}: face refers to vertex "
                             f"{idx[r, c]} but the file has {n} vertices")
        idx = np.where(idx > 0, idx - 1, before + idx)
        fan = np.stack([idx[:, [0, j, j + 1]] for j in range(1, k - 1)], axis=1)
        tris.append(fan.reshape(-1, 3))
        keys.append((sel[:, None] * int(lengths.max()) + np.arange(k - 2)).ravel())
    order = np.argsort(np.concatenate(keys), kind="stable")
    return np.concatenate(tris)[order]


def _is_int(token):
    try:
        int(token)
        return True
    except ValueError:
        return False


def _content_lines(text):
    """(line number, tokens) of the lines that hold something, comments removed."""
    for line_no, line in enumerate(text.splitlines(), 1):
        tokens = line.split("#", 1)[0].split()
        if tokens:
            yield line_no, tokens


def _count(path, token, what):
    if not _INDEX.match(token):
        raise InputError(f"{path}: the header's {what} {token!r} is not a count")
    return int(token)


def _index_list(path, tokens, line_no, what):
    """Vertex indices of one face line; each must be a plain non-negative integer."""
    for t in tokens:
        if not _INDEX.match(t):
            raise InputError(f"{path}: line {line_no}: {what} {t!r} is not a vertex index "
                             "(a non-negative integer)")
    return [int(t) for t in tokens]


def _next_row(path, lines, count, done, what):
    """The next (line number, tokens), or the refusal of a file cut short."""
    try:
        return next(lines)
    except StopIteration:
        raise InputError(f"{path}: is truncated: the header says {count} {what} but the "
                         f"file has {done}") from None


def _read_off(path, text):
    lines = _content_lines(text)
    try:
        line_no, tokens = next(lines)
    except StopIteration:
        raise InputError(f"{path}: is empty; an OFF file starts with `OFF`") from None
    if not re.fullmatch(r"(ST)?C?N?4?n?OFF", tokens[0]):
        raise InputError(f"{path}: does not start with `OFF`; it is not an OFF file")
    if tokens[0] != "OFF" and tokens[0] not in ("COFF", "NOFF", "CNOFF"):
        raise InputError(f"{path}: {tokens[0]} files are not supported; save it as plain OFF")
    counts = tokens[1:]
    if not counts:
        try:
            line_no, counts = next(lines)
        except StopIteration:
            raise InputError(f"{path}: ends after `OFF`; the vertex and face counts are "
                             "missing") from None
    if len(counts) < 2:
        raise InputError(f"{path}: line {line_no}: the header needs the vertex and face counts")
    nv = _count(path, counts[0], "vertex count")
    nf = _count(path, counts[1], "face count")
    need = 6 if tokens[0] in ("NOFF", "CNOFF") else 3
    vertices = []
    for k in range(nv):
        line_no, row = _next_row(path, lines, nv, k, "vertices")
        if len(row) < need:
            raise InputError(f"{path}: line {line_no}: a vertex needs {need} numbers, got "
                             f"{len(row)}")
        vertices.append(_floats(path, "vertex coordinates", row[:3], line_no))
    faces = []
    for f in range(nf):
        line_no, row = _next_row(path, lines, nf, f, "faces")
        k = _index_list(path, row[:1], line_no, "the face's vertex count")[0]
        if k < 3 or len(row) < 1 + k:
            raise InputError(f"{path}: line {line_no}: a face is `k i1 ... ik` with k >= 3 "
                             "indices")
        faces.extend(_fan(_index_list(path, row[1:1 + k], line_no, "face entry")))
    return (np.array(vertices, dtype=np.float64).reshape(-1, 3),
            np.array(faces, dtype=np.int64).reshape(-1, 3))


def _ply_header(path, data):
    """Parse a PLY header: (format, [(element, count, [(name, type, count_type)])], offset)."""
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise InputError(f"{path}: is not a PLY file (no `ply` ... `end_header` header)")
    newline = data.find(b"\n", end)
    offset = len(data) if newline < 0 else newline + 1
    fmt, elements = None, []
    for line in data[:end].decode("latin-1").splitlines()[1:]:
        tokens = line.split()
        if not tokens or tokens[0] in ("comment", "obj_info"):
            continue
        if tokens[0] == "format" and len(tokens) >= 2:
            fmt = tokens[1]
        elif tokens[0] == "element" and len(tokens) == 3:
            elements.append((tokens[1], _count(path, tokens[2], f"{tokens[1]} count"), []))
        elif tokens[0] == "property" and elements:
            if len(tokens) == 5 and tokens[1] == "list":
                if tokens[2] not in _PLY_TYPES or tokens[3] not in _PLY_TYPES:
                    raise InputError(f"{path}: unknown PLY type in `{line.strip()}`")
                elements[-1][2].append((tokens[4], _PLY_TYPES[tokens[3]], _PLY_TYPES[tokens[2]]))
            elif len(tokens) == 3 and tokens[1] in _PLY_TYPES:
                elements[-1][2].append((tokens[2], _PLY_TYPES[tokens[1]], None))
            else:
                raise InputError(f"{path}: cannot read the PLY header line `{line.strip()}`")
        else:
            raise InputError(f"{path}: cannot read the PLY header line `{line.strip()}`")
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise InputError(f"{path}: PLY format {fmt!r} is not ascii, binary_little_endian or "
                         "binary_big_endian")
    return fmt, elements, offset


def _read_ply(path, data):
    fmt, elements, offset = _ply_header(path, data)
    names = [e[0] for e in elements]
    if "vertex" not in names:
        raise InputError(f"{path}: the PLY header declares no `vertex` element")
    vprops = [p[0] for p in elements[names.index("vertex")][2]]
    if not {"x", "y", "z"} <= set(vprops):
        raise InputError(f"{path}: the PLY vertex element lacks x, y or z")
    read = _ply_ascii if fmt == "ascii" else _ply_binary
    values = read(path, data, offset, elements, "<" if fmt == "binary_little_endian" else ">")
    vertex = values["vertex"]
    vertices = np.stack([np.asarray(vertex[a], dtype=np.float64) for a in "xyz"], axis=1)
    faces = np.zeros((0, 3), dtype=np.int64)
    if "face" in values:
        face = values["face"]
        lists = [k for k, p in enumerate(elements[names.index("face")][2]) if p[2] is not None]
        key = next((elements[names.index("face")][2][k][0] for k in lists
                    if elements[names.index("face")][2][k][0] in ("vertex_indices",
                                                                  "vertex_index")), None)
        if key is None:
            raise InputError(f"{path}: the PLY face element has no `vertex_indices` list")
        polys = face[key]
        faces = _polys_to_triangles(path, polys)
    return vertices, faces


def _polys_to_triangles(path, polys):
    """(F, 3) int64 from a list of index arrays, or a 2D array of equal-length lists."""
    if isinstance(polys, np.ndarray) and polys.ndim == 2:
        if polys.shape[1] < 3:
            raise InputError(f"{path}: a face has fewer than 3 vertices")
        k = polys.shape[1]
        idx = polys.astype(np.int64)
        return np.stack([idx[:, [0, i, i + 1]] for i in range(1, k - 1)], axis=1).reshape(-1, 3)
    tris = []
    for f, poly in enumerate(polys):
        if len(poly) < 3:
            raise InputError(f"{path}: face {f} has {len(poly)} vertices; a face needs 3 or more")
        tris.extend(_fan([int(i) for i in poly]))
    return np.array(tris, dtype=np.int64).reshape(-1, 3)


def _ply_ascii(path, data, offset, elements, _order):
    text = data[offset:].decode("latin-1")
    lines = (ln.split() for ln in text.splitlines())
    lines = (t for t in lines if t)
    values = {}
    line_no = 0
    for name, count, props in elements:
        scalar = all(p[2] is None for p in props)
        rows = []
        for k in range(count):
            try:
                tokens = next(lines)
            except StopIteration:
                raise InputError(f"{path}: is truncated: the header says {count} {name} "
                                 f"elements but the file has {k}") from None
            line_no += 1
            if scalar:
                if len(tokens) != len(props):
                    raise InputError(f"{path}: {name} {k}: expected {len(props)} values, got "
                                     f"{len(tokens)}")
                rows.append(tokens)
                continue
            row, pos = [], 0
            for pname, ptype, ctype in props:
                if pos >= len(tokens):
                    raise InputError(f"{path}: {name} {k}: too few values")
                if ctype is None:
                    row.append(_ply_value(path, tokens[pos], ptype, name, k))
                    pos += 1
                    continue
                n = _ply_value(path, tokens[pos], ctype, name, k)
                if n < 0 or pos + 1 + n > len(tokens):
                    raise InputError(f"{path}: {name} {k}: the list says {n} values but the "
                                     "line has fewer")
                entries = tokens[pos + 1:pos + 1 + n]
                if name == "face":  # vertex indices: plain non-negative integers only
                    entries = _index_list(path, entries, f"{line_no} of the data", "face entry")
                else:
                    entries = [_ply_value(path, t, ptype, name, k) for t in entries]
                row.append(entries)
                pos += 1 + n
            if pos != len(tokens):
                raise InputError(f"{path}: {name} {k}: {len(tokens) - pos} values more than "
                                 "the header declares")
            rows.append(row)
        if scalar:
            table = np.array(rows, dtype=object).reshape(count, len(props))
            values[name] = {p[0]: _ply_column(path, table[:, j], p[1], name)
                            for j, p in enumerate(props)}
        else:
            values[name] = {p[0]: [r[j] for r in rows] for j, p in enumerate(props)}
    return values


def _ply_value(path, token, ptype, element, k):
    if ptype[0] == "f":
        try:
            return float(token)
        except ValueError:
            raise InputError(f"{path}: {element} {k}: {token!r} is not a number") from None
    if not re.fullmatch(r"[+-]?\d+", token) or (ptype[0] == "u" and token.startswith("-")):
        raise InputError(f"{path}: {element} {k}: {token!r} is not an integer of type "
                         f"{ptype}")
    return int(token)


def _ply_column(path, column, ptype, element):
    if ptype[0] == "f":
        try:
            return column.astype(np.float64)
        except ValueError:
            raise InputError(f"{path}: a {element} value is not a number") from None
    return np.array([_ply_value(path, t, ptype, element, k) for k, t in enumerate(column)],
                    dtype=np.int64)


def _ply_binary(path, data, offset, elements, order):
    values = {}
    pos = offset
    for name, count, props in elements:
        if all(p[2] is None for p in props):
            dtype = np.dtype([(p[0], order + p[1]) for p in props])
            size = dtype.itemsize * count
            if pos + size > len(data):
                raise InputError(f"{path}: is truncated: the header says {count} {name} "
                                 f"elements, the file holds {(len(data) - pos) // dtype.itemsize}")
            table = np.frombuffer(data, dtype=dtype, count=count, offset=pos)
            values[name] = {p[0]: table[p[0]] for p in props}
            pos += size
            continue
        values[name], pos = _ply_binary_lists(path, data, pos, name, count, props, order)
    return values


def _ply_binary_lists(path, data, pos, name, count, props, order):
    """An element with list properties: the fast path assumes every list as long as the
    first (all triangles, or all quads) and checks it; otherwise it walks the records."""
    truncated = InputError(f"{path}: is truncated inside its {count} {name} elements")
    if count == 0:
        return {p[0]: np.zeros((0, 3), np.int64) for p in props}, pos
    lens, probe = [], pos
    for pname, ptype, ctype in props:
        if ctype is None:
            probe += np.dtype(ptype).itemsize
            continue
        if probe + np.dtype(ctype).itemsize > len(data):
            raise truncated
        n = int(np.frombuffer(data, order + ctype, 1, probe)[0])
        lens.append(n)
        probe += np.dtype(ctype).itemsize + n * np.dtype(ptype).itemsize
    fields, li = [], 0
    for pname, ptype, ctype in props:
        if ctype is None:
            fields.append((pname, order + ptype))
        else:
            fields.append((pname + "#n", order + ctype))
            fields.append((pname, order + ptype, (lens[li],)))
            li += 1
    dtype = np.dtype(fields)
    if pos + dtype.itemsize * count <= len(data):
        table = np.frombuffer(data, dtype=dtype, count=count, offset=pos)
        if all((table[p[0] + "#n"] == n).all() for p, n in
               zip([p for p in props if p[2] is not None], lens)):
            return {p[0]: table[p[0]] for p in props}, pos + dtype.itemsize * count
    out = {p[0]: [] for p in props}
    for _ in range(count):
        for pname, ptype, ctype in props:
            if ctype is None:
                size = np.dtype(ptype).itemsize
                if pos + size > len(data):
                    raise truncated
                out[pname].append(np.frombuffer(data, order + ptype, 1, pos)[0])
                pos += size
                continue
            csize = np.dtype(ctype).itemsize
            if pos + csize > len(data):
                raise truncated
            n = int(np.frombuffer(data, order + ctype, 1, pos)[0])
            pos += csize
            size = n * np.dtype(ptype).itemsize
            if n < 0 or pos + size > len(data):
                raise truncated
            out[pname].append(np.frombuffer(data, order + ptype, n, pos))
            pos += size
    return out, pos


def _read_other(path):
    import trimesh

    try:
        mesh = trimesh.load(path, process=False, force="mesh")
    except Exception as exc:  # trimesh raises many types for a malformed file
        text = str(exc).strip().splitlines()
        raise InputError(f"{path}: cannot be read as a mesh "
                         f"({text[0][:160] if text else type(exc).__name__})") from None
    vertices = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=np.float64)
    faces = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64)
    return vertices.reshape(-1, 3), faces.reshape(-1, 3)


# ------------------------------------------------------------------------------- writing


def _rows(key, array):
    fmt = "%.17g" if array.dtype.kind == "f" else "%d"
    lines = [" ".join([key] * (key is not None) + [fmt % x for x in row]) for row in array]
    return "".join(line + "\n" for line in lines)


def _ply_bytes(vertices, faces):
    head = ("ply\nformat binary_little_endian 1.0\n"
            f"element vertex {len(vertices)}\n"
            "property double x\nproperty double y\nproperty double z\n"
            f"element face {len(faces)}\n"
            "property list uchar int vertex_indices\nend_header\n").encode()
    record = np.dtype([("n", "u1"), ("i", "<i4", (3,))])
    table = np.empty(len(faces), dtype=record)
    table["n"] = 3
    table["i"] = faces
    return head + vertices.astype("<f8").tobytes() + table.tobytes()

