"""The ``lerobot-matt`` command line: one module per subcommand."""
