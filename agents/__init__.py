"""One process per robot, observer or actor: `python -m agents --id obs2 --role observer ...`."""
