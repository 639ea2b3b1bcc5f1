"""Set a diffusion model file's own RM guidance weight (the header's `rm_guidance`, dm-rm's default for that
model), leaving its weights byte for byte. How the shipped Panda model got 0.5 (BENCHMARKS.md, issue 21):

    python3 python/bench/set_model_rm_guidance.py robots/panda_diffusion.dm 0.5

A model file is `RMPLAN-DM1\\n`, the header's length (u64, little-endian), the JSON header, then the weights block.
"""

import json
import struct
import sys

MAGIC = b"RMPLAN-DM1\n"


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: set_model_rm_guidance.py MODEL.dm WEIGHT")
    path, weight = sys.argv[1], float(sys.argv[2])
    if not weight >= 0.0 or weight == float("inf"):
        sys.exit(f"the weight must be a finite number >= 0, got {sys.argv[2]}")
    data = open(path, "rb").read()
    if not data.startswith(MAGIC):
        sys.exit(f"{path}: not an rmplan diffusion model")
    at = len(MAGIC)
    (length,) = struct.unpack("<Q", data[at:at + 8])
    header = json.loads(data[at + 8:at + 8 + length])
    header["rm_guidance"] = weight
    encoded = json.dumps(header, separators=(",", ":")).encode()
    with open(path, "wb") as out:
        out.write(MAGIC + struct.pack("<Q", len(encoded)) + encoded + data[at + 8 + length:])


if __name__ == "__main__":
    main()
