"""``python -m mol_drum``: the command line (see :mod:`mol_drum.io.cli`).

The commands of higher layers (``compare``, ``movie``, ``sweep``, ``fit``, ``analyse`` and
``track``, its deprecated name, ``study``) register themselves here, so that io never imports
upward.
"""

import signal
import sys


class _Terminated(KeyboardInterrupt):
    """SIGTERM while the heavy modules load."""


def _terminated(signum, frame):
    raise _Terminated()


def main(argv=None) -> int:
    """The command line; Ctrl-C (130) or SIGTERM (143) while scipy and scikit-sundae load
    ends in one line, as it does later (:func:`mol_drum.io.cli.main`). The process is
    mol_drum's own, so its allocator is tuned for many solves (:mod:`mol_drum.batch.malloc`)."""
    previous = signal.signal(signal.SIGTERM, _terminated)
    try:
        from .analysis import cli as analysis_cli
        from .analysis import compare
        from .batch import cli as batch_cli
        from .batch.malloc import tune_malloc
        from .inverse import cli as inverse_cli
        from .inverse import study_cli
        from .io import movie
        from .io.cli import main as cli_main
    except KeyboardInterrupt as exc:
        terminated = isinstance(exc, _Terminated)
        sys.stderr.write(f"mol_drum: {'terminated' if terminated else 'interrupted'}; "
                         "nothing written\n")
        return 143 if terminated else 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    tune_malloc()
    return cli_main(argv, extra=(movie.register, compare.register, batch_cli.register,
                                 analysis_cli.register, inverse_cli.register,
                                 study_cli.register))


if __name__ == "__main__":
    sys.exit(main())
