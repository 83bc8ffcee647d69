"""Command line of tricontact (``python -m tricontact`` and the ``tricontact`` script).

Without ``--headless`` it serves the viser web UI (``tricontact.app.server``, imported only
then); with ``--headless`` it runs the scene to ``--t-end`` and writes the CSV and
the Fig. 4 PNG (``tricontact.app.headless``).  Bad input prints one line naming the
parameter and exits 2; a run that had to stop writes what it has and exits 1.
"""
from __future__ import annotations

import argparse
import sys

from tricontact.sim import (FORMULATIONS, KERNELS, METHODS, STABILIZATIONS, InputError, DEFAULT_ACCURACY, default_accuracy, implied_settings,
                            load_scene, parse_override)
from .run_request import web_ui_scene

#: Exit status of bad input (scene, option, assembly).
EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``tricontact: error: ...``, exit 2), like the model's."""

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="tricontact",
        description="One body translating over a flexible body through three moving contact points "
                    "(the paper's Section V cart on a plate). Serves a web UI, or runs headless.")
    p.add_argument("--scene", default="paper", help="shipped scene name or path to a scene TOML file (default: paper)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key, e.g. --set cart.mass=50 --set initial.eta1=-10 (repeatable)")
    p.add_argument("--modes", type=int, help="number of plate modes (the N lowest; default: the scene's)")
    p.add_argument("--basis", choices=("analytic", "fe"),
                   help="plate modes: analytic (Eq. 27, default) or fe (Bogner-Fox-Schmit finite elements, "
                        "slopes interpolated with the element's shape functions)")
    p.add_argument("--fe-elements", type=int, help="elements per side of the FE plate mesh (default 16)")
    p.add_argument("--small-angle", action="store_true", help="the paper's small-angle kinematics instead of exact")
    p.add_argument("--tol", type=float, help="local relative error tolerance of the integrator (default: the scene's, 1e-9)")
    p.add_argument("--accuracy", type=float, metavar="METRES",
                   help="a global error bound on X, Y, Z and w_mid over the run, m, from which --method auto "
                        "picks the cheapest method and step (calibrated; the trigonometric methods where they "
                        "apply); default unless --tol is given (then auto runs DOP853 at --tol): 1e-9 headless, "
                        "1e-6 in the web UI")
    p.add_argument("--check-accuracy", action="store_true",
                   help="headless: run a second, finer run and print the estimated actual error beside the "
                        "prediction")
    p.add_argument("--method", choices=METHODS,
                   help="integrator (default: the scene's, auto: dop853 unless the top mode is stiff, then radau); rk4 and midpoint are fixed-step (--dt); "
                        "nullspace integrates independent coordinates exactly on the constraints")
    p.add_argument("--dt", type=float, help="step of the fixed-step methods rk4, midpoint, trig, trig4 and trig6, s")
    p.add_argument("--kernel", choices=KERNELS,
                   help="inner loop of trig, trig4 and trig6: numba (compiled), numpy, "
                        "or auto (default: numba when installed and the run has >= 2000 steps)")
    p.add_argument("--stabilization", choices=STABILIZATIONS,
                   help="constraint stabilisation (default: the scene's, projection); energy = projection plus "
                        "energy constraint control; baumgarte gains via --set solver.baumgarte_alpha=... ")
    p.add_argument("--formulation", choices=FORMULATIONS,
                   help="eliminated (the paper's approach 1, default), augmented (approach 2) or inertial "
                        "(independent check)")
    g = p.add_argument_group("headless run")
    g.add_argument("--headless", action="store_true", help="run without a server and write the trajectory files")
    g.add_argument("--t-end", type=float, help="simulated time to run, s (default: the scene's output.t_end, 100, or "
                                               "its drive's arrival where output.end = \"arrival\")")
    g.add_argument("--dt-out", type=float, help="output sample interval, s (default: the scene's, 0.1)")
    g.add_argument("--out", default="run.csv", help="trajectory CSV path; the Fig. 4 PNG goes beside it (default: run.csv)")
    g.add_argument("--no-plot", action="store_true", help="do not write the Fig. 4 PNG")
    g.add_argument("--columns", metavar="LIST",
                   help="CSV columns to write: comma-separated names or patterns (X,w_mid,'eta*','f?_n'); "
                        "t always; default: all (a run with 1024 modes writes 1000+ columns)")
    g.add_argument("--quiet", action="store_true", help="no progress lines")
    g.add_argument("--html", metavar="PATH",
                   help="also write the run as one self-contained HTML replay that plays offline (the web UI's "
                        "player, the parameters and the Fig. 4 plot; the scene is run a second time, sampled for "
                        "the picture)")
    g.add_argument("--html-fps", type=float, default=10.0,
                   help="frames of the replay per simulated second, at most 10 (default: 10)")
    g.add_argument("--html-grid", type=int, default=61,
                   help="grid vertices along the body's longer side in the replay (default: 61)")
    g.add_argument("--html-max-mb", type=float, default=25.0,
                   help="largest replay written, MB; a larger one is refused before the run (default: 25)")
    s = p.add_argument_group("web UI")
    s.add_argument("--host", default="127.0.0.1", help="address to bind (default: 127.0.0.1, this machine only)")
    s.add_argument("--port", type=int, default=8080, help="port to serve on (default: 8080)")
    s.add_argument("--grid", type=int, default=61, help="plate grid vertices per side (default: 61)")
    s.add_argument("--time-scale", type=float, default=5.0,
                   help="simulated seconds per wall-clock second, 0.1 to 100 (default: 5)")
    s.add_argument("--presenter", action="store_true",
                   help="classroom mode: browsers watch (camera, timeline view, exports) and only a presenter, "
                        "who types the key printed at start into 'Presenter key', changes the run")
    s.add_argument("--presenter-key", metavar="KEY",
                   help="the presenter key of --presenter (default: a random one, printed at start)")
    return p


def scene_from_args(args: argparse.Namespace):
    """The scene the options describe (scene file, then --set, then the shorthand options)."""
    overrides = dict(parse_override(item) for item in args.overrides)
    shorthands = {"plate.modes": args.modes, "plate.basis": args.basis, "plate.fe_elements": args.fe_elements, "solver.tol": args.tol, "solver.accuracy": args.accuracy, "solver.method": args.method,
                  "solver.stabilization": args.stabilization, "solver.formulation": args.formulation,
                  "solver.dt": args.dt, "solver.kernel": args.kernel,
                  "output.t_end": args.t_end, "output.dt_out": args.dt_out}
    overrides.update({k: v for k, v in shorthands.items() if v is not None})
    if args.t_end is not None:      # a time given ends the run there, not on the drive's arrival
        overrides["output.end"] = "t_end"
    if args.method is not None:     # --method trig alone: the formulation and stabilisation it implies
        for key, value in implied_settings(args.method).items():
            overrides.setdefault(key, value)
    if args.small_angle:
        overrides["solver.small_angle"] = True
    return load_scene(args.scene, overrides)


def solver_choices(args: argparse.Namespace) -> tuple[str, ...]:
    """The solver options given on the command line, by :func:`tricontact.sim.runner.default_accuracy`'s names
    (``--tol``, ``--stabilization``, ``--formulation`` turn the default accuracy target off)."""
    return tuple(k for k in ("tol", "stabilization", "formulation", "method") if getattr(args, k, None) is not None)


def _ending_process() -> None:
    """This process exits next (a headless run of the command itself, not a caller's :func:`main`): the
    objects it made are left out of the collector's passes at shutdown (:func:`gc.freeze`), which would
    otherwise traverse every object numba, scipy and the run created before the interpreter can exit.
    Every output file is closed by then, and the interpreter still flushes stdout and stderr."""
    import gc

    gc.freeze()


def main(argv: list[str] | None = None) -> int:
    """The command: ``argv`` (default ``sys.argv[1:]``, the program's own: then a headless run ends the
    process quickly, :func:`_ending_process`); the exit status."""
    program = argv is None
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["sweep"]:            # tricontact sweep ...: parameter studies (tricontact.app.sweep_command)
        from tricontact.app.sweep_command import main as sweep_main

        return sweep_main(argv[1:])
    args = build_parser().parse_args(argv)
    try:
        scene = scene_from_args(args)
        if args.headless:
            from tricontact.app.headless import run_headless

            # the one default of run() and tricontact sweep: auto on the fast core at HEADLESS_ACCURACY
            target = default_accuracy(scene, DEFAULT_ACCURACY if args.accuracy is None else args.accuracy,
                                      solver_choices(args))
            if target != scene.solver.accuracy:
                scene = scene.replace(**{"solver.accuracy": target})

            status = run_headless(scene, args)
            if program:
                _ending_process()
            return status
        from tricontact.app.server import serve

        scene = web_ui_scene(scene, tol_given=args.tol is not None, accuracy_given=args.accuracy is not None)
        return serve(scene, host=args.host, port=args.port, grid=args.grid, time_scale=args.time_scale,
                     presenter=args.presenter or args.presenter_key is not None, presenter_key=args.presenter_key)
    except InputError as exc:
        print(f"tricontact: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
