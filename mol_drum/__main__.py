"""``python -m mol_drum``: the command line (see :mod:`mol_drum.io.cli`).

The commands of higher layers (``compare``, ``movie``, and ``sweep``, ``track``, ``fit``
when installed) register themselves here, so that io never imports upward.
"""

import sys


def main(argv=None) -> int:
    """The command line; a Ctrl-C while scipy and scikit-sundae load ends in one line."""
    try:
        from .analysis import cli as analysis_cli, compare
        from .batch import cli as batch_cli
        from .inverse import cli as inverse_cli
        from .io import movie
        from .io.cli import main as cli_main
    except KeyboardInterrupt:
        sys.stderr.write("mol_drum: interrupted; nothing written\n")
        return 130
    return cli_main(argv, extra=(movie.register, compare.register, batch_cli.register,
                                    inverse_cli.register, analysis_cli.register))


if __name__ == "__main__":
    sys.exit(main())
