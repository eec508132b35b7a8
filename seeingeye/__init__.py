"""The top floor: the `seeingeye` command line, the launcher, the recorder and its views, the
live view, the router and the benchmarks. Nothing but the tests imports it."""
