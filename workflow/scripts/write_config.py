"""Write the pipeline's effective config (Snakemake's ``config`` after profile and command-line
overrides) as YAML: what the tables, figures and claims read, and what ``verify`` re-derives them
with.

    python workflow/scripts/write_config.py --json '{"total_steps": 320, ...}' --out results/config.yaml
"""

from __future__ import annotations

import argparse
import json

from pipeline import config_text

from clars.io import atomic_write


def write_config(config: dict, out) -> None:
    """Keys in the config's own order; atomically, so a half-written file never looks complete."""
    atomic_write(out, config_text(config))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", required=True, help="the config as a JSON object")
    parser.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    write_config(json.loads(args.json), args.out)


if __name__ == "__main__":
    main()
