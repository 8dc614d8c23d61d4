#!/usr/bin/env python3
"""Independent CDR check of ringpack's Rust message types (called by tests/cdr_interop.rs).

The Rust test writes, for every case, the bytes ros2-client would put on the wire
(`<case>.rust.cdr`: 4-byte encapsulation header + little-endian CDR) and the values it
encoded (`cases.json`). This script, using the `rosbags` package and the `.msg` text of
`msg/msg/*.msg` (parsed with rosbags' own parser, registered beside the standard
std_msgs/builtin_interfaces/diagnostic_msgs types of its built-in typestore):

1. deserialises the Rust bytes and compares the result with the expected values;
2. serialises the expected values and compares the bytes with the Rust bytes;
3. writes its own bytes to `<case>.py.cdr` so the Rust side can decode them in turn.

Exit status: 0 all cases agree, 1 some case differs, 3 rosbags (or numpy) is missing.
Install: python3 -m pip install rosbags
"""

import argparse
import json
import math
import sys
from pathlib import Path

try:
    import numpy as np
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg
    from rosbags.typesys.store import Nodetype
except ImportError as exc:  # pragma: no cover - environment problem
    print(
        f"cdr_check.py: cannot import rosbags/numpy ({exc}); "
        "install with: python3 -m pip install rosbags",
        file=sys.stderr,
    )
    sys.exit(3)

PACKAGE = "ringpack_msgs"

# rosbags deserialises numeric sequences to numpy arrays of these dtypes.
DTYPES = {
    "bool": np.bool_,
    "int8": np.int8,
    "uint8": np.uint8,
    "byte": np.uint8,
    "char": np.uint8,
    "int16": np.int16,
    "uint16": np.uint16,
    "int32": np.int32,
    "uint32": np.uint32,
    "int64": np.int64,
    "uint64": np.uint64,
    "float32": np.float32,
    "float64": np.float64,
}


def load_typestore(msg_dir: Path):
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(msg_dir.glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"{PACKAGE}/msg/{path.stem}"))
    if not types:
        raise SystemExit(f"cdr_check.py: no .msg files in {msg_dir}")
    store.register(types)
    return store


def field_defs(store, typename):
    _consts, fields = store.fielddefs[typename]
    return fields


def build(store, typename, value, where):
    """A rosbags message of `typename` from the JSON value `value`."""
    fields = field_defs(store, typename)
    names = [name for name, _ in fields]
    if not isinstance(value, dict):
        raise ValueError(f"{where}: expected an object for {typename}, got {value!r}")
    if sorted(names) != sorted(value):
        raise ValueError(
            f"{where}: fields of {typename} in .msg {names} != in Rust JSON {list(value)}"
        )
    kwargs = {}
    for name, desc in fields:
        kwargs[name] = build_field(store, desc, value[name], f"{where}.{name}")
    return store.types[typename](**kwargs)


def build_field(store, desc, value, where):
    kind, rest = desc
    if kind == Nodetype.BASE:
        return value
    if kind == Nodetype.NAME:
        return build(store, rest, value, where)
    if kind in (Nodetype.SEQUENCE, Nodetype.ARRAY):
        (elem_kind, elem_rest), _count = rest
        if not isinstance(value, list):
            raise ValueError(f"{where}: expected a list, got {value!r}")
        if elem_kind == Nodetype.BASE:
            base = elem_rest[0]
            if base == "string":
                return list(value)
            return np.array(value, dtype=DTYPES[base])
        return [build(store, elem_rest, v, f"{where}[{i}]") for i, v in enumerate(value)]
    raise ValueError(f"{where}: unsupported field kind {kind}")


def to_plain(store, typename, msg):
    """The message as JSON-like Python values, following the .msg field order."""
    out = {}
    for name, desc in field_defs(store, typename):
        out[name] = plain_field(store, desc, getattr(msg, name))
    return out


def plain_field(store, desc, value):
    kind, rest = desc
    if kind == Nodetype.BASE:
        return value.item() if hasattr(value, "item") else value
    if kind == Nodetype.NAME:
        return to_plain(store, rest, value)
    (elem_kind, elem_rest), _count = rest
    if elem_kind == Nodetype.BASE:
        return [v.item() if hasattr(v, "item") else v for v in value]
    return [to_plain(store, elem_rest, v) for v in value]


def same(a, b):
    """Exact equality, telling -0.0 from 0.0."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        try:
            fa, fb = float(a), float(b)
        except (TypeError, ValueError):
            return False
        return fa == fb and math.copysign(1, fa) == math.copysign(1, fb)
    if isinstance(a, bool) != isinstance(b, bool):
        return False
    return a == b


def first_difference(a: bytes, b: bytes) -> str:
    for i, (x, y) in enumerate(zip(a, b)):
        if x != y:
            return f"first difference at byte {i}: rust {x:#04x}, rosbags {y:#04x}"
    return f"lengths differ: rust {len(a)}, rosbags {len(b)}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--msg-dir", type=Path, required=True, help="the msg/msg directory")
    ap.add_argument("--cases", type=Path, required=True, help="directory with cases.json")
    args = ap.parse_args()

    store = load_typestore(args.msg_dir)
    cases = json.loads((args.cases / "cases.json").read_text())
    failures = 0
    for case in cases:
        name, typename, expected = case["name"], case["type"], case["value"]
        rust_bytes = (args.cases / f"{name}.rust.cdr").read_bytes()
        problems = []
        if typename not in store.types:
            problems.append(f"type {typename} unknown to rosbags")
        else:
            try:
                decoded = store.deserialize_cdr(rust_bytes, typename)
                got = to_plain(store, typename, decoded)
                if not same(got, expected):
                    problems.append(f"decoded Rust bytes differ:\n  got      {got}\n  expected {expected}")
            except Exception as exc:  # noqa: BLE001 - report any decoder failure
                problems.append(f"rosbags cannot decode the Rust bytes: {exc!r}")
            try:
                ours = bytes(store.serialize_cdr(build(store, typename, expected, name), typename))
                (args.cases / f"{name}.py.cdr").write_bytes(ours)
                if ours != rust_bytes:
                    problems.append(
                        "bytes differ: " + first_difference(rust_bytes, ours)
                        + f"\n  rust    {rust_bytes.hex()}\n  rosbags {ours.hex()}"
                    )
            except Exception as exc:  # noqa: BLE001
                problems.append(f"rosbags cannot encode the expected values: {exc!r}")
        if problems:
            failures += 1
            print(f"FAIL {name} ({typename}):")
            for p in problems:
                print(f"  {p}")
        else:
            print(f"ok   {name} ({typename}, {len(rust_bytes)} bytes)")
    print(f"{len(cases) - failures} passed, {failures} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
