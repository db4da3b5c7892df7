#!/usr/bin/python3
"""The python-can reference for `bench/run`: read a candump log with python-can's
CanutilsLogReader and unpack the three positions of the default layout (examples/mill-turn.dbc:
X, Y, C_ActualPosition, 32-bit signed little-endian at bit 0, factor 0.0001), the way a
monitoring script would without a DBC library. Prints the frame count and the last positions so
that the work cannot be skipped."""
import struct
import sys
import time

from can.io import CanutilsLogReader

POSITIONS = {0x181: "X", 0x182: "Y", 0x183: "C"}


def main(path):
    t0 = time.perf_counter()
    unpack = struct.Struct("<i").unpack_from
    frames = 0
    last = {}
    for msg in CanutilsLogReader(path):
        frames += 1
        axis = POSITIONS.get(msg.arbitration_id)
        if axis is not None and len(msg.data) >= 4:
            last[axis] = unpack(msg.data)[0] * 0.0001
    seconds = time.perf_counter() - t0
    # The loop's own time, without interpreter start-up and imports: the fairest figure for it.
    print(frames, " ".join(f"{a}={last.get(a)}" for a in "XYC"), f"seconds={seconds:.6f}")


if __name__ == "__main__":
    main(sys.argv[1])
