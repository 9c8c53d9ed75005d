"""The ``btc`` command line: one module per subcommand, listed in ``main.COMMANDS``."""
