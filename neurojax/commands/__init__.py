"""One module per `neurojax` subcommand."""
