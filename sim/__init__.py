"""The embedded world: for now the in-process step simulator and the paper's experiments."""
