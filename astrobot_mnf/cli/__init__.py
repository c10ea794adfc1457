"""The ``astrobot-mnf`` command line: one module per subcommand."""
