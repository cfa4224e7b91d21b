"""``python -m app <command>``: serve the studio, submit batch jobs, run the emulator."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    """Dispatch to a subcommand's own ``main``."""
    args = sys.argv[1:] if argv is None else argv
    commands = {
        "serve": "app.serve",
        "batch": "app.jobs.cli",
        "kernels": "app.kernels.cli",
        "emulator": "app.devices.emulator",
    }
    if not args or args[0] in ("-h", "--help") or args[0] not in commands:
        print(
            "usage: python -m app {serve,batch,kernels,emulator} [options]"
            "   (python -m app serve --help)"
        )
        return 0 if args and args[0] in ("-h", "--help") else 2
    from app.process.interrupt import (
        ctrl_c_received,
        exit_on_ctrl_c,
        leave_interrupted,
        remember_ctrl_c,
    )

    if args[0] == "serve":  # until it serves, nothing to wind down: Ctrl-C exits at once
        exit_on_ctrl_c()
    else:
        remember_ctrl_c()
    import importlib

    try:
        if args[0] == "serve":  # answers its first request sooner (see app.process.startup)
            from app.process import startup

            startup.begin()
        module = importlib.import_module(commands[args[0]])
        if ctrl_c_received():  # raised inside library code that swallowed it
            raise KeyboardInterrupt
        return int(module.main(args[1:]) or 0)
    except KeyboardInterrupt:  # Ctrl-C while the command still imports: no traceback
        leave_interrupted()


if __name__ == "__main__":
    raise SystemExit(main())
elif __name__ == "__mp_main__":
    # A job worker process starting (multiprocessing imports this module first): Ctrl-C in the
    # terminal reaches the whole process group, and the server stops its workers itself.
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
