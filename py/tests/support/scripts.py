"""Script folders as ``ld-cli run`` writes them, cut down to what the coordinator's
``--run`` reads (the handshake variables, the ``ld_sync`` counts, the manifest)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

from ldcore.sync import fnv1a64


def write_parts(
    folder: Path,
    port: int,
    counts: dict[str, int],
    run_id: str,
    plan_hash: str,
    override: Mapping[str, Mapping[str, str]] | None = None,
) -> Path:
    """``folder/scripts``: each arm's parts (part k reports windows 2k-1 and 2k; every part
    but the last ends with its ``part`` line, the last with ``bye``) and ``scripts.json``.
    ``override``: per arm, handshake variables whose value its parts carry instead (e.g.
    ``{"right": {"LD_RUN_ID": '"0000"'}}``), the manifest listing them as they are."""
    scripts = folder / "scripts"
    scripts.mkdir(parents=True, exist_ok=True)
    manifest: dict[str, object] = {"run_id": run_id, "plan_hash": plan_hash}
    for arm, n in counts.items():
        values = {
            "LD_SYNC_HOST": '"127.0.0.1"',
            "LD_SYNC_PORT": str(port),
            "LD_RUN_ID": f'"{run_id}"',
            "LD_PLAN_HASH": f'"{plan_hash}"',
        }
        values.update((override or {}).get(arm, {}))
        parts = []
        for k in range(1, n + 1):
            lines = [f"def {arm}_drawing_{k:03}():"]
            lines += [f"  {key} = {value}" for key, value in values.items()]
            lines.append(f"  LD_PART = {k}")
            lines += [f"  ld_sync({w}, 0)" for w in (2 * k - 1, 2 * k)]
            if k < n:
                lines.append(f'  socket_send_line("part {arm} {k} {2 * k}", "ld")')
            else:
                lines.append('  socket_send_line("bye", "ld")')
            lines.append("end")
            data = ("\n".join(lines) + "\n").encode()
            name = f"{arm}.{k:03}.script"
            (scripts / name).write_bytes(data)
            parts.append({"part": k, "file": name, "bytes": len(data), "fnv1a64": fnv1a64(data)})
        manifest[arm] = {"parts": parts}
    (scripts / "scripts.json").write_text(json.dumps(manifest, indent=2))
    return scripts
