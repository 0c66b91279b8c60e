"""Plain data between the grader and a student's kernel: JSON, never pickles.

The grader (``python -m kr5lib.grade``) runs every checker in its own process. Each time a
checker calls the student's function, the arguments go to the kernel as JSON text
(:func:`dumps`), the kernel calls the function (:func:`serve`) and hands back its value, or the
type and message of what it raised, as JSON again. Arrays travel as their list, dtype and
shape; tuples, lists, dicts with text keys, numbers, text, booleans and None as themselves.
Anything else comes back as an :class:`Opaque` stand-in that no comparison accepts.

>>> import numpy as np
>>> loads(dumps((np.arange(3, dtype=np.int16), 2.5, None, "A1")))
(array([0, 1, 2], dtype=int16), 2.5, None, 'A1')
>>> loads(dumps({"x": [1, (2, 3)]}))
{'x': [1, (2, 3)]}
"""
from __future__ import annotations

import json
import math
import time
import traceback

import numpy as np

__all__ = ["dumps", "loads", "Opaque", "WireError", "serve", "MIME", "MAX_BYTES"]

#: The mimetype of the display message that carries a reply from the kernel.
MIME = "application/x-kr5-reply+json"

#: The largest reply the grader reads (bytes of JSON).
MAX_BYTES = 64 * 1024 * 1024

_MAX_DEPTH = 32
_DTYPE_KINDS = "biuf"           # bool, int, unsigned, float: the arrays that may travel


class WireError(ValueError):
    """A message that is not the plain data described in the module doc."""


class Opaque:
    """What came back when the student's value was none of the plain kinds (a stand-in that
    shows the type and the value's text, and is no number, array or text).

    >>> Opaque("Foo", "<Foo at 0x1>")
    <a Foo object: <Foo at 0x1>>
    """

    def __init__(self, type_name: str, text: str):
        self.type_name, self.text = str(type_name), str(text)

    def __repr__(self) -> str:
        return f"<a {self.type_name} object: {self.text}>"

    def __eq__(self, other):
        return False

    __hash__ = None


def _encode(v, depth=0):
    if depth > _MAX_DEPTH:
        raise WireError("the value is nested too deeply")
    if v is None or isinstance(v, (bool, str)):
        return v
    if isinstance(v, (int, np.integer)) and not isinstance(v, np.bool_):
        return int(v)
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return f if math.isfinite(f) else {"__float__": repr(f)}
    if isinstance(v, np.ndarray):
        if v.dtype.kind in _DTYPE_KINDS:
            flat = [_encode(x) for x in v.ravel().tolist()] if v.dtype.kind == "f" else v.ravel().tolist()
            return {"__ndarray__": flat, "dtype": v.dtype.str, "shape": list(v.shape)}
        if v.dtype.kind == "O":
            return {"__objarray__": [_encode(x, depth + 1) for x in v.tolist()]}
        return _opaque(v)
    if isinstance(v, tuple):
        return {"__tuple__": [_encode(x, depth + 1) for x in v]}
    if isinstance(v, list):
        return [_encode(x, depth + 1) for x in v]
    if isinstance(v, dict) and all(isinstance(k, str) for k in v):
        return {"__dict__": {k: _encode(x, depth + 1) for k, x in v.items()}}
    return _opaque(v)


def _opaque(v):
    try:
        text = repr(v)
    except Exception:
        text = "?"
    return {"__opaque__": type(v).__name__, "repr": text[:300]}


def dumps(value) -> str:
    """``value`` as JSON text (see the module doc for the kinds that travel)."""
    return json.dumps(_encode(value), allow_nan=False, separators=(",", ":"))


def _decode(v, depth=0):
    if depth > _MAX_DEPTH:
        raise WireError("the value is nested too deeply")
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    if isinstance(v, list):
        return [_decode(x, depth + 1) for x in v]
    if not isinstance(v, dict) or len(v) == 0:
        raise WireError(f"unexpected {type(v).__name__} in a message")
    if "__ndarray__" in v:
        dtype = np.dtype(str(v.get("dtype", "")))
        if dtype.kind not in _DTYPE_KINDS:
            raise WireError(f"an array of dtype {dtype} cannot travel")
        shape = tuple(int(n) for n in v.get("shape", ()))
        flat = [_decode(x, depth + 1) if isinstance(x, dict) else x for x in v["__ndarray__"]]
        arr = np.array(flat, dtype=dtype)
        if arr.size != math.prod(shape):
            raise WireError(f"an array of {arr.size} values cannot have the shape {shape}")
        return arr.reshape(shape)
    if "__float__" in v:
        return float(v["__float__"])
    if "__tuple__" in v:
        return tuple(_decode(x, depth + 1) for x in v["__tuple__"])
    if "__dict__" in v:
        return {str(k): _decode(x, depth + 1) for k, x in v["__dict__"].items()}
    if "__objarray__" in v:
        return np.array([_decode(x, depth + 1) for x in v["__objarray__"]], dtype=object)
    if "__opaque__" in v:
        return Opaque(v["__opaque__"], v.get("repr", ""))
    raise WireError(f"unexpected keys {sorted(v)[:3]} in a message")


def loads(text: str):
    """The value :func:`dumps` wrote (raises :class:`WireError` on anything else)."""
    if len(text) > MAX_BYTES:
        raise WireError(f"the message is larger than {MAX_BYTES} bytes")
    try:
        data = json.loads(text)
    except (ValueError, RecursionError) as e:
        raise WireError(f"not JSON: {e}") from None
    return _decode(data)


def _where(exc: BaseException) -> str:
    """The innermost frame of the student's own code (a notebook cell) as ' (line N of your cell: code)'."""
    frames = [f for f in traceback.extract_tb(exc.__traceback__)
              if f.filename.startswith("<") or "ipykernel_" in f.filename]
    if not frames:
        return ""
    f = frames[-1]
    code = (f.line or "").strip()
    return f" (line {f.lineno} of your cell" + (f": {code})" if code else ")")


def serve(expression: str, args_json: str, kwargs_json: str = "{}", forbid: tuple = ()) -> None:
    """Kernel side of one call: evaluate ``expression`` (the name of the student's function) in
    the notebook's namespace, call it with the arguments of ``args_json`` (and the keyword
    arguments of ``kwargs_json``), and display the
    reply with the mimetype :data:`MIME`: ``{"value": ...}``, or ``{"raised": type, "bases":
    [builtin base names], "message": ..., "where": ...}``, or ``{"missing": message}`` when
    the name is not defined, and ``"seconds"``: the process time the call took. ``forbid``
    names what the task forbids the function to call (:func:`kr5lib.grading.core.forbidding`)."""
    from IPython import get_ipython
    from IPython.display import display

    ns = get_ipython().user_ns
    reply = {}
    try:
        func = eval(expression, ns)
    except NameError as e:
        reply = {"missing": str(e)}
    else:
        args, kwargs = loads(args_json), loads(kwargs_json)
        t0 = time.process_time()
        try:
            if forbid:
                from .core import forbidding
                with forbidding(forbid):
                    value = func(*args, **kwargs)
            else:
                value = func(*args, **kwargs)
        except BaseException as e:          # the grader decides what it means; KeyboardInterrupt included
            reply = {"raised": type(e).__name__, "message": str(e)[:2000], "where": _where(e),
                     "bases": [c.__name__ for c in type(e).__mro__ if c.__module__ == "builtins"],
                     "module": type(e).__module__}
        else:
            try:
                reply = {"value": json.loads(dumps(value))}
            except (WireError, ValueError, TypeError, RecursionError) as e:
                reply = {"value": {"__opaque__": type(value).__name__, "repr": f"cannot be sent: {e}"}}
        reply["seconds"] = time.process_time() - t0
    display({MIME: reply}, raw=True)


def judge_main() -> None:
    """The subprocess of :func:`kr5lib.grading.core.isolated`: read ``[module, name, args, graded]``
    as JSON from stdin, call the function, and write ``{"value": ...}``, ``{"mismatch": message}``
    or ``{"error": message}`` as JSON to stdout."""
    import importlib
    import sys

    from . import core
    module, name, args, graded = loads(sys.stdin.read())
    if graded:
        core._SECRET = 0            # messages as when grading (no expected values)
    try:
        func = importlib.import_module(module)
        for part in name.split("."):
            func = getattr(func, part)
        reply = {"value": json.loads(dumps(func(*args)))}
    except core.Mismatch as e:
        reply = {"mismatch": str(e)[:4000]}
    except Exception as e:
        reply = {"error": f"{type(e).__name__}: {str(e)[:2000]}"}
    sys.stdout.write(json.dumps(reply))
