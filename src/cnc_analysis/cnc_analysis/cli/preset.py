"""``cnc-preset``: a machine preset (the YAML ``--machine`` reads) from the
user's own controller.

    cnc-preset from-linuxcnc my_mill.ini --out my.yaml [--base linuxcnc]
    cnc-preset from-grbl settings.txt --out my.yaml [--base paper]

The INI's (or ``$$`` dump's) axis limits, units, servo period, tool table,
subroutine path and parameter file go into the preset; the drives' servo
parameters that a controller's configuration does not hold come from the
base preset. Every key read or ignored: docs/presets.md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cnc_analysis.io.preset_import import import_grbl, import_linuxcnc, write_preset
from cnc_analysis.model.machine import load_machine
from cnc_base import exits
from cnc_base.cli import ArgumentParser
from cnc_base.files import add_input_limit_argument, guard_stdout


@guard_stdout("cnc-preset")
def main(argv=None) -> int:
    ap = ArgumentParser(prog="cnc-preset", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_input_limit_argument(ap)
    sub = ap.add_subparsers(dest="cmd", required=True)
    for cmd, what, base in (
        ("from-linuxcnc", "a LinuxCNC INI file (its HAL files beside it)", "linuxcnc"),
        ("from-grbl", "a grbl/grblHAL $$ dump (one $N=value a line)", "paper"),
    ):
        p = sub.add_parser(cmd, help=f"a preset from {what}")
        p.add_argument("source", type=Path, help=what)
        p.add_argument("--out", type=Path, required=True, help="the preset YAML to write (for --machine)")
        p.add_argument(
            "--base",
            default=base,
            help=f"preset (name or YAML) whose drive parameters the result keeps (default {base})",
        )
        p.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    args = ap.parse_args(argv)
    try:
        if args.out.exists() and not args.force:
            raise ValueError(f"--out {args.out} exists; give another file or --force")
        if args.out.suffix not in (".yaml", ".yml"):
            raise ValueError(f"--out {args.out}: a preset is a .yaml file (--machine reads it by its suffix)")
        imp = import_linuxcnc(args.source) if args.cmd == "from-linuxcnc" else import_grbl(args.source)
        notes = write_preset(imp, args.out, args.base)

        m = load_machine(args.out)  # the written file reads back as a preset (else: a bug here, said in one line)
    except (ValueError, OSError) as exc:
        print(f"cnc-preset: error: {exc}", file=sys.stderr)
        return exits.USAGE
    lim = m.limits
    assert lim is not None, "an imported preset always has its limits"
    print(
        f"wrote {args.out}: machine {m.name!r}, X vmax {lim.vmax_m_s[0] * 60e3:.6g} mm/min amax "
        f"{lim.amax_m_s2[0] * 1e3:.6g} mm/s^2, Y vmax {lim.vmax_m_s[1] * 60e3:.6g} mm/min amax "
        f"{lim.amax_m_s2[1] * 1e3:.6g} mm/s^2, units {m.linear_units}"
        + (f", servo period {m.servo_period_s * 1e3:g} ms" if m.servo_period_s else "")
    )
    for n in notes:
        print(f"  {n}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
