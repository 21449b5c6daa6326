"""A digest of the machine code of the one-joint loop compiled for the ``paper_va`` SMC and AFC: for comparing two
source trees without timing them.

Two trees whose loops have the same instruction count and digest run the same instructions, so they are equally
fast whatever the load of the machine. Run it with ``PYTHONPATH`` at each tree's ``src`` and a fresh
``NUMBA_CACHE_DIR`` (numba keeps no assembly for a loop it loads from its cache); it compiles the loop for the
lanes of :file:`bench_onejoint_cpu_time.py`'s batch (256 runs, one thread). Names that carry a source digest
(the compiled functions' symbols, numba's pickled constants) are blanked before the digest. Prints one JSON line:
law -> [lane count, instruction count, digest]; with a folder argument, it also writes the normalised assembly
there (``<law>.s``), for ``diff``.

Usage::

    PYTHONPATH=path/to/src NUMBA_CACHE_DIR=$(mktemp -d) python benchmarks/loop_asm_digest.py [folder]
"""

from __future__ import annotations

import hashlib
import json
import re
import sys
from pathlib import Path

import payloadctl as pc
from payloadctl import scenarios
from payloadctl.simulation import simulate_batch
from payloadctl.simulation._kernels import kernels_for


def normalised(asm: str) -> list[str]:
    """The assembly's instructions and block labels, comments, directives and digest-carrying names blanked."""
    lines = []
    for line in asm.splitlines():
        line = line.split("#")[0].strip()
        if not line or (line.startswith(".") and not line.startswith(".LBB")):
            continue
        line = re.sub(r"_ZN[A-Za-z0-9_$]+", "SYM", line)
        line = re.sub(r"[A-Za-z0-9_$.]*__[0-9a-z_]*[0-9a-f]{10}[A-Za-z0-9_$.]*", "SYM", line)
        line = re.sub(r"picklebuf\.[0-9a-f]+", "picklebuf", line)
        lines.append(line)
    return lines


def main() -> None:
    arm = pc.DelftArm()
    runs = [{"payload": 0.5 + 0.001 * i} for i in range(256)]
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else None
    out = {}
    for law in ("smc", "afc"):
        controller = scenarios.paper_va().controller(law)
        simulate_batch(arm, controller, runs, threads=1, duration=0.01)
        kernel = kernels_for(arm, controller.kernels).run_lanes
        for signature in kernel.signatures:
            lines = normalised(kernel.inspect_asm(signature))
            if folder is not None:
                folder.mkdir(parents=True, exist_ok=True)
                (folder / f"{law}.s").write_text("\n".join(lines))
            count = sum(1 for line in lines if not line.endswith(":"))
            digest = hashlib.sha1("\n".join(lines).encode()).hexdigest()[:12]
            out[law] = [len(signature[1]), count, digest]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
