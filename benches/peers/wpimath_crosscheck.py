#!/usr/bin/env python3
"""Cross-check `swerve kinematics ik|fk --json` against WPILib's wpimath (robotpy-wpimath) on
random robots and commands: field-relative, discretize, inverse kinematics about a random centre
of rotation, the simple desaturation, and forward kinematics. Exits 1 on any disagreement beyond 1e-9.

Usage: benches/peers/wpimath_crosscheck.py [CASES]   (needs: pip install robotpy-wpimath)
"""

import json
import math
import random
import subprocess
import sys
from pathlib import Path

try:
    from wpimath.geometry import Rotation2d, Translation2d
    from wpimath.kinematics import ChassisSpeeds, SwerveDrive4Kinematics, SwerveModuleState
except ImportError:
    sys.exit("robotpy-wpimath is not installed: pip install robotpy-wpimath")

ROOT = Path(__file__).resolve().parents[2]
TOL = 1e-9


BIN = ROOT / "target" / "release" / "swerve"


def swerve(args):
    out = subprocess.run([str(BIN), *args, "--json"], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def angle_diff_deg(a, b):
    d = (a - b) % 360.0
    return min(d, 360.0 - d)


def main():
    cases = int(sys.argv[1]) if len(sys.argv) > 1 else 100
    subprocess.run(["cargo", "build", "--quiet", "--release"], cwd=ROOT, check=True)
    rng = random.Random(6831)
    worst = 0.0
    for case in range(cases):
        mods = [(rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6)) for _ in range(4)]
        vx, vy, w = rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(-8, 8)
        cor = (rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5))
        vmax = rng.uniform(0.5, 5.0)
        margs = []
        for x, y in mods:
            margs += ["--module", f"{x!r},{y!r}"]
        heading = rng.uniform(-180, 180)
        dt = rng.choice([0.005, 0.02, 0.1])
        ours = swerve(["kinematics", "ik", "--vx", repr(vx), "--vy", repr(vy), "--omega", repr(w),
                       "--field", "--heading-deg", repr(heading), "--discretize", repr(dt),
                       "--cor", f"{cor[0]!r},{cor[1]!r}", "--max-speed-mps", repr(vmax), *margs])
        kin = SwerveDrive4Kinematics(*[Translation2d(x, y) for x, y in mods])
        robot = ChassisSpeeds.fromFieldRelativeSpeeds(vx, vy, w, Rotation2d.fromDegrees(heading))
        robot = ChassisSpeeds.discretize(robot, dt)
        r = ours["robot_relative"]
        e = max(abs(r["vx_mps"] - robot.vx), abs(r["vy_mps"] - robot.vy),
                abs(r["omega_rad_s"] - robot.omega))
        worst = max(worst, e)
        if e > TOL:
            sys.exit(f"case {case}: field-relative + discretize ours {r} vs wpimath {robot}")
        states = kin.toSwerveModuleStates(robot, Translation2d(*cor))
        states = SwerveDrive4Kinematics.desaturateWheelSpeeds(states, vmax)
        for o, s in zip(ours["modules"], states):
            e = max(abs(o["speed_mps"] - s.speed), angle_diff_deg(o["angle_deg"], s.angle.degrees()))
            worst = max(worst, e)
            if e > TOL:
                sys.exit(f"case {case}: IK module {o['name']} ours {o} vs wpimath "
                         f"({s.speed}, {s.angle.degrees()})")
        # Forward kinematics of random module states.
        rs = [(rng.uniform(-4, 4), rng.uniform(-180, 180)) for _ in range(4)]
        sargs = []
        for v, d in rs:
            sargs += ["--state", f"{v!r}@{d!r}"]
        ours = swerve(["kinematics", "fk", *sargs, *margs])["chassis"]
        c = kin.toChassisSpeeds(tuple(SwerveModuleState(v, Rotation2d.fromDegrees(d)) for v, d in rs))
        e = max(abs(ours["vx_mps"] - c.vx), abs(ours["vy_mps"] - c.vy), abs(ours["omega_rad_s"] - c.omega))
        worst = max(worst, e)
        if e > TOL:
            sys.exit(f"case {case}: FK ours {ours} vs wpimath ({c.vx}, {c.vy}, {c.omega})")
    print(f"{cases} random robots: field-relative, discretize, IK (with CoR), desaturate and FK "
          "agree with wpimath; "
          f"worst difference {worst:.3g}")


if __name__ == "__main__":
    main()
