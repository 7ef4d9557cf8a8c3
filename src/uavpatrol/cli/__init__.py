"""Thin command-line entry points. Each module here with a ``register(subparsers)``
function adds one or more ``uavpatrol`` subcommands; the library does the work."""
