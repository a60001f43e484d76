"""What decides a study's results, as text: a store compares it before it resumes.

A store keeps the fingerprint of the study that wrote it (:meth:`SQLiteStore.open`): one
entry per field, each a short JSON text or a SHA-256 digest of a long one. A study whose
fingerprint differs in any field is refused, with the fields named, so a store never answers
a different study with its old numbers.

The fields (see :func:`fingerprint`): ``lgraph`` (its version), ``target`` (kind and name),
``model`` (a digest of the compiled model's generated code, its parameter names and values,
states, inputs and outputs; for a closed loop also its parameter values and blocks; for a
function target its qualified name and code), ``t_span``, ``inputs``, ``options`` (the
simulation options), ``metrics`` (each column's definition) and, for a prebuilt system from
the command line, ``settings`` (the system, its ``--set`` values, the ``--input`` values and
the start). Values are described by content, never by object identity: numbers by ``repr``,
arrays by a digest of their bytes, functions by their qualified name and a digest of their
source (or of their byte code when the source cannot be read), other objects by their type
and attributes.
"""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import json
import types
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["code_digest", "describe", "differences", "digest", "fingerprint", "model_content"]

#: Nesting depth to which :func:`describe` follows attributes and containers.
DEPTH = 6
#: Longest value shown in a refusal before it is cut.
SHOWN = 160


def digest(text: str) -> str:
    """``sha256:<hex>`` of a text."""
    return "sha256:" + hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()


def _code_bytes(code: types.CodeType) -> str:
    parts = [code.co_code.hex(), repr(code.co_names), repr(code.co_varnames)]
    for c in code.co_consts:
        parts.append(_code_bytes(c) if isinstance(c, types.CodeType) else repr(c))
    return "|".join(parts)


def code_digest(fn: Any) -> str:
    """Qualified name and a digest of the code of a function (or of a callable object's
    ``__call__``): its source text when it can be read, else its byte code.

    Examples
    --------
    >>> code_digest(len).startswith("builtins.len ")
    True
    """
    target = fn
    if not isinstance(fn, (types.FunctionType, types.MethodType, types.BuiltinFunctionType,
                           type)):
        target = type(fn).__call__
    name = (f"{getattr(fn, '__module__', None) or type(fn).__module__}."
            f"{getattr(fn, '__qualname__', None) or type(fn).__qualname__}")
    try:
        text = inspect.getsource(target)
    except (OSError, TypeError):
        code = getattr(getattr(target, "__func__", target), "__code__", None)
        text = _code_bytes(code) if code is not None else name
    return f"{name} {digest(text)}"


def describe(obj: Any, depth: int = DEPTH) -> Any:
    """A JSON-serialisable description of a value by its content (never its identity).

    Examples
    --------
    >>> describe({"V_s": 1, "t": (0, 2.5)})
    {'V_s': '1.0', 't': ['0.0', '2.5']}
    """
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, (int, np.integer, float, np.floating)):  # 2 and 2.0 alike
        return repr(float(obj)) if abs(obj) < 2**53 else repr(obj)
    if isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj)
        if a.dtype == object:
            return [describe(v, depth - 1) for v in a.ravel().tolist()]
        return {"array": list(a.shape), "dtype": str(a.dtype),
                "bytes": "sha256:" + hashlib.sha256(a.tobytes()).hexdigest()}
    if depth <= 0:
        return type(obj).__qualname__
    if isinstance(obj, Mapping):
        return {str(k): describe(v, depth - 1) for k, v in sorted(obj.items(), key=_key)}
    if isinstance(obj, (list, tuple)):
        return [describe(v, depth - 1) for v in obj]
    if isinstance(obj, (set, frozenset)):
        return sorted((describe(v, depth - 1) for v in obj), key=str)
    if isinstance(obj, (types.FunctionType, types.MethodType, types.BuiltinFunctionType)):
        out: dict[str, Any] = {"function": code_digest(obj)}
        cells = getattr(obj, "__closure__", None) or ()
        if cells:
            out["closure"] = [describe(_cell(c), depth - 1) for c in cells]
        return out
    kind = f"{type(obj).__module__}.{type(obj).__qualname__}"
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        fields = {f.name: describe(getattr(obj, f.name), depth - 1)
                  for f in dataclasses.fields(obj)}
        return {"type": kind, **fields}
    state = getattr(obj, "__dict__", None)
    if isinstance(state, dict):
        out = {"type": kind, **{k: describe(v, depth - 1) for k, v in sorted(state.items())
                                if not k.startswith("__")}}
        if callable(obj):
            out["call"] = code_digest(obj)
        return out
    text = repr(obj)
    return {"type": kind} if " at 0x" in text else {"type": kind, "repr": text}


def _key(item: tuple[Any, Any]) -> str:
    return str(item[0])


def _cell(c: Any) -> Any:
    try:
        return c.cell_contents
    except ValueError:  # an empty cell
        return None


def _text(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=True)


def fingerprint(target: Any, swept: Any = ()) -> dict[str, str]:
    """``{field: text}`` of everything that decides a point's result for ``target`` (a sweep
    target with a ``fingerprint_fields(swept)`` method; see the module docstring) besides the
    values of the ``swept`` names."""
    from lgraph.version import __version__

    fields = {"lgraph": __version__, **target.fingerprint_fields(tuple(swept))}
    out = {}
    for k, v in fields.items():
        text = v if isinstance(v, str) else _text(describe(v))
        out[k] = text if len(text) <= SHOWN else digest(text)
    return out


def model_content(model: Any) -> str:
    """A digest of a compiled :class:`~lgraph.numerics.NumericModel`'s content: its name,
    generated code, and the names of its parameters, states, inputs, outputs and algebraic
    variables (the parameter values are a field of their own)."""
    parts = {"name": model.name, "source": model.source,
             "parameters": list(model.parameter_names), "states": list(model.states),
             "inputs": list(model.inputs), "outputs": list(model.outputs),
             "algebraic": list(model.algebraic)}
    return digest(_text(parts))


#: What a changed field usually means, shown after it.
HINTS = {
    "lgraph": "another lgraph version",
    "target": "another model, system or function",
    "model": "other equations: an edited netlist, another system or function",
    "values": "other fixed parameter values: an edited netlist or --set",
    "settings": "other --set or --input values or start of the system",
    "inputs": "other --input values",
    "t_span": "another --t-end",
    "options": "other --points, --integrator, --rtol, --atol or --x0",
    "metrics": "other --metric definitions",
}


def differences(stored: Mapping[str, str], new: Mapping[str, str]) -> list[str]:
    """One line per field that differs: ``field: stored X, this study Y``."""
    out = []
    for k in [*new, *(k for k in stored if k not in new)]:
        a, b = stored.get(k), new.get(k)
        if a != b:
            hint = f" ({HINTS[k]})" if k in HINTS else ""
            out.append(f"{k}{hint}: stored {_cut(a)}, this study {_cut(b)}")
    return out


def _cut(v: str | None) -> str:
    if v is None:
        return "(none)"
    return v if len(v) <= SHOWN else v[:SHOWN - 3] + "..."
