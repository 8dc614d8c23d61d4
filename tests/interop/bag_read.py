#!/usr/bin/env python3
"""Reads a rosbag2 MCAP directory with two independent readers and prints what they saw
(called by tests/node_crash.rs after `ringpack bag repair`).

1. rosbags: `rosbags.rosbag2.Reader` (metadata.yaml) and `AnyReader`, which decodes every
   message with the definitions embedded in the bag's schemas;
2. mcap: `mcap.reader.make_reader` (the seeking reader: it needs the summary section and the
   end magic) with `mcap_ros2.decoder.DecoderFactory`, decoding every message.

Prints one JSON object: per reader, the message count of every topic, and the header stamps
(ns) of the topic ending in /ringpack/ring_states. Exit status: 0 both read the bag, 1 a reader failed, 3 a
package is missing. Install: python3 -m pip install -r tests/requirements.txt
"""

import argparse
import json
import sys
from pathlib import Path

try:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader
except ImportError as exc:  # pragma: no cover - environment problem
    print(f"bag_read.py: cannot import rosbags/mcap/mcap_ros2 ({exc})", file=sys.stderr)
    sys.exit(3)


def stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def read_rosbags(bag: Path):
    with Reader(bag) as r:
        meta = {c.topic: c.msgcount for c in r.connections}
    counts, stamps = {}, []
    with AnyReader([bag]) as r:
        for conn, _t, raw in r.messages():
            msg = r.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic.endswith("/ringpack/ring_states"):
                stamps.append(stamp_ns(msg))
    return {"metadata": meta, "counts": counts, "ring_states": stamps}


def read_mcap(bag: Path):
    files = sorted(bag.glob("*.mcap"))
    counts, stamps = {}, []
    for f in files:
        with open(f, "rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            summary = reader.get_summary()
            if summary is None:
                raise RuntimeError(f"{f}: no summary section")
            for _schema, channel, _message, msg in reader.iter_decoded_messages():
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                if channel.topic.endswith("/ringpack/ring_states"):
                    stamps.append(stamp_ns(msg))
    return {"counts": counts, "ring_states": stamps}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--msg-dir", type=Path, required=False)
    ap.add_argument("--bag", type=Path, required=True)
    a = ap.parse_args()
    out = {}
    try:
        out["rosbags"] = read_rosbags(a.bag)
    except Exception as exc:  # noqa: BLE001 - report any reader failure
        print(f"FAIL: rosbags: {type(exc).__name__}: {exc}")
        return 1
    try:
        out["mcap"] = read_mcap(a.bag)
    except Exception as exc:  # noqa: BLE001
        print(f"FAIL: mcap: {type(exc).__name__}: {exc}")
        return 1
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
