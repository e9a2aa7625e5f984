"""The ``harpy-wbc`` command line.

``harpy-wbc info [--json FILE|-]`` prints the robot's figures. Bad input exits 2 with a message
naming it, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys

from harpy_wbc.errors import HarpyError


def _write_json(obj: dict, target: str) -> None:
    text = json.dumps(obj, indent=None if target == "-" else 2)
    if target == "-":
        print(text)
    else:
        with open(target, "w") as fh:
            fh.write(text + "\n")


def _cmd_info(args) -> int:
    from harpy_wbc.model.figures import robot_figures
    from harpy_wbc.model.robot import load_harpy

    figures = robot_figures(load_harpy(args.urdf))
    if args.json:
        _write_json(figures, args.json)
        if args.json == "-":
            return 0
    print(f"Harpy ({figures['urdf']})")
    print(f"  mass                {figures['mass_kg']:.3f} kg")
    print(f"  standing height     {figures['standing_height_m']:.3f} m   (hip {figures['hip_height_m']:.3f} m)")
    print(f"  width               {figures['width_m']:.3f} m")
    print(f"  leg reach           {figures['leg_reach_m'][0]:.3f} .. {figures['leg_reach_m'][1]:.3f} m")
    print(f"  thrust              2 x {figures['thrust_max_n']:.1f} N, thrust-to-weight {figures['thrust_to_weight']:.2f}, "
          f"lateral arm {figures['thruster_lateral_arm_m']:.3f} m")
    print(f"  joints              {figures['joint_peak_torque_nm']} N m peak, {figures['joint_max_velocity_radps']} rad/s")
    spring = figures["ankle_spring"]
    print(f"  ankle springs       {spring['stiffness_npm']:.0f} N/m, preload {spring['preload_n']:.1f} N, "
          f"stroke {spring['stroke_m'] * 1000:.0f} mm")
    print(f"  friction            {figures['friction']}")
    print("  joint limits")
    for name, lim in figures["joint_limits"].items():
        print(f"    {name:<22} {lim['lower']:>8.2f} .. {lim['upper']:>7.2f} {lim['unit']:<3}  "
              f"effort {lim['effort']:.1f}, velocity {lim['velocity']:.1f}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="harpy-wbc", description="Whole-body control for Harpy, a thruster-assisted biped.")
    sub = parser.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="print the robot's figures (mass, heights, joint limits, thrust-to-weight)")
    info.add_argument("--json", metavar="FILE", help="also write the figures as JSON ('-' prints only JSON)")
    info.add_argument("--urdf", metavar="FILE", help="a URDF other than robots/harpy_urdf/harpy.urdf")
    info.set_defaults(func=_cmd_info)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except HarpyError as exc:
        print(f"harpy-wbc: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"harpy-wbc: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
