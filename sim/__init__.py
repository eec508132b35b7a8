"""The world when no lab is at hand: the step simulator and the paper's experiments, virtual
e-pucks behind pseudo-terminals, unicycle physics, the rendered ceiling camera, the world
process, and network-namespace hosts for the host tests."""
