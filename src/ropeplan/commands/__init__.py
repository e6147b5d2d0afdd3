"""The bodies of the ``ropeplan`` subcommands, one module per group; :mod:`ropeplan.cli` parses the arguments and
calls them (importing a command's module only when it runs, so ``--help`` needs no simulator)."""
