"""One module per `seeingeye` command: the thin shell around the pure core."""
