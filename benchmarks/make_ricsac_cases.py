"""Write the ``[impact]`` and ``[solve]`` sections of the RICSAC cases from the published data.

    .venv/bin/python benchmarks/make_ricsac_cases.py [--check]

``cases/ricsac_01.toml`` .. ``ricsac_06.toml`` hold the vehicles and crush profiles as published
(written by hand, with their sources). This script appends, after the line :data:`MARKER`, each test's
impact configuration and the evidence of its reconstruction, from ``data/ricsac/``:

- the frame: SAE axes (x along vehicle 1's approach, y to its right, angles clockwise). Vossou and
  Koulocheris (2018) give the velocities in a frame of their own whose sign conventions are not
  documented; read with counter-clockwise angles and x reversed (``x = -x_V``, ``y = y_V``, yaw rates
  negated) they put vehicle 1 at heading 0, vehicle 2 at 120 deg (tests 1, 2, 6; at 10 deg in tests 3
  to 5, standing), the crush plane's normal at -150 deg (their Gamma = -30 deg; -170 deg for
  Gamma = -10 deg), and reproduce the published PDOFs' signs (vehicle 1 -30 deg, vehicle 2 +30 deg in
  the front-to-side tests) and AiDamage's delta-omega signs;
- the impact centre of each vehicle: the centroid of its damage area (seed 001: "the common velocity
  is reached at the centroid of the damaged area"; :func:`invrecon.models.crush.damage_centroid`),
  the same point CRASH3's damage moment arm passes through;
- the approach directions: the headings (the test vehicles ran straight at constant speed); the
  impact speeds in ``[impact]`` are only the starting point (the solve starts from its crash3 estimate
  where it has one), 10 m/s for a moving car, 0 for a standing one;
- unknowns: both impact speeds (flat between 1 mph and 150 mph; from 0 for the standing cars of tests 3
  to 5, so that the solve can find them standing), the restitution and the impulse ratio (fraction of
  the critical ratio), with the priors of ``priors/impact.csv``, and both crush stiffness scales (the
  A and B of the data are CRASH3 category defaults, not the test cars' own: their log-normal prior,
  sigma 0.228, is the categories' spread, ``invrecon.inverse.problem.STIFFNESS_SIGMA_LOG``);
- evidence: both crush profiles (the case's, CRASH3 energies with the solve's pairing, sd 15 %); the
  separation velocities of Vossou's Table 2 (tests 1, 3 to 6) with an sd of 1.0 m/s per component
  (the data's README: her impact and separation velocities close the linear momentum only to 4 to
  15 %, so they are evidence with errors of that size: 1 m/s is 10 to 20 % of the separation speeds);
  for test 2, which has no separation velocities, the post-impact travel directions measured by Jones
  and Baum (via Neades, Table 5.9) with an sd of 5 deg. Vossou's yaw rates are not used: her test 1
  vehicle 2 reads 0.0 rad/s (not measured, by the look of it) and her conventions are not documented.

No value here is fitted to the measured impact speeds or delta-V the reconstruction is judged on.
``--check`` only verifies that the files on disk are what the script writes.
"""

from __future__ import annotations

import csv
import sys
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data" / "ricsac"
MARKER = "# --- [impact] and [solve]: written by benchmarks/make_ricsac_cases.py from data/ricsac/ ---"
FRONT_TO_SIDE = (1, 2, 6)
SEPARATION_SD = "1.0 m/s"
DIRECTION_SD = "5 deg"


def _rows(name: str) -> dict[int, dict[str, str]]:
    with (DATA / name).open(encoding="utf-8") as file:
        return {int(row["test"]): row for row in csv.DictReader(file)}


def centroid(spec) -> tuple[float, float]:
    """The damage centroid (forward, right of the CG) [m] of a case vehicle's crush profile."""
    from invrecon.models.crush import damage_centroid
    from invrecon.workflows.damage import face_geometry

    crush = spec.crush
    distance, _ = face_geometry(spec, crush.side)
    x, y = damage_centroid(np.asarray(crush.model_depths()), crush.width, crush.offset, distance, crush.side)
    return float(x), float(y)


def sections(test: int, head: str) -> str:
    """The ``[impact]`` and ``[solve]`` text of one test, for the case whose vehicles are ``head``."""
    from invrecon.case import parse_case

    case = parse_case(tomllib.loads(head), f"ricsac_{test:02d}")
    side = test in FRONT_TO_SIDE
    heading2 = 120.0 if side else 10.0
    normal = -150.0 if side else -170.0
    centres = [centroid(case.vehicle(vid)) for vid in ("v1", "v2")]
    lines = [
        MARKER,
        "[impact]",
        f'crush_plane_angle = "{normal:g} deg"   # normal to vehicle 2\'s '
        + ("right side" if side else "rear")
        + ", from vehicle 2 into vehicle 1",
        "restitution = 0.10                # start and prior: priors/impact.csv",
        "impulse_ratio_fraction = 0.90     # start and prior: priors/impact.csv",
        "",
    ]
    for vid, heading, speed, (x, y) in zip(
        ("v1", "v2"), (0.0, heading2), ("10 m/s", "10 m/s" if side else "0 m/s"), centres, strict=True
    ):
        lines += [
            "[[impact.vehicles]]",
            f'id = "{vid}"',
            f'impact_centre = ["{100 * x:.1f} cm", "{100 * y:.1f} cm"]   # the damage centroid',
            f'heading = "{heading:g} deg"',
            f'speed = "{speed}"                 # the starting point only',
            "",
        ]
    lines += [
        "[solve]",
        'unknowns = ["speed.v1", "speed.v2", "restitution", "impulse_ratio_fraction",',
        '            "stiffness.v1", "stiffness.v2"]   # A, B: CRASH3 category defaults, not this car\'s',
        "crush_energy_sd = 0.15",
        "starts = 2",
        "",
    ]
    velocities = _rows("ricsac_vossou2018_velocities.csv").get(test)
    measured = _rows("ricsac_tests_measured.csv")[test]
    for k, vid in enumerate(("v1", "v2"), start=1):
        lines += ["[[solve.vehicles]]", f'id = "{vid}"']
        if not side and vid == "v2":
            lines.append('speed_bounds = ["0 m/s", "67 m/s"]   # from 0: the struck car may be standing')
        if velocities is not None:
            vx, vy = -float(velocities[f"Vf{k}x_ms"]), float(velocities[f"Vf{k}y_ms"])
            lines += [
                f'separation = {{ velocity = ["{vx:.2f} m/s", "{vy:.2f} m/s"], '
                f'velocity_sd = "{SEPARATION_SD}", source = "Vossou and Koulocheris 2018, Table 2" }}',
            ]
        else:
            direction = float(measured[f"v{k}_postimpact_travel_dir_deg_JonesBaum_via_neades_T5_9"])
            lines += [
                f'separation = {{ travel_direction = "{direction:g} deg", '
                f'travel_direction_sd = "{DIRECTION_SD}", '
                'source = "Jones and Baum via Neades 2011, Table 5.9" }',
            ]
        lines.append("")
    return "\n".join(lines)


def written(path: Path, test: int) -> str:
    """The case file's text with its generated sections."""
    text = path.read_text(encoding="utf-8")
    head = text.split(MARKER)[0].rstrip() + "\n\n"
    return head + sections(test, head)


def main(argv: list[str]) -> int:
    status = 0
    for test in range(1, 7):
        path = ROOT / "cases" / f"ricsac_{test:02d}.toml"
        text = written(path, test)
        if "--check" in argv:
            if path.read_text(encoding="utf-8") != text:
                print(f"{path.name}: differs from what the script writes")
                status = 1
        else:
            path.write_text(text, encoding="utf-8")
            print(f"wrote {path}")
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
