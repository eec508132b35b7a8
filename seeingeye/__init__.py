"""What every seeing-eye process shares: the grid model, map files, cell labels."""
