"""The ground floor every process and command stands on, importing nothing else of ours: the
grid model and map files, the floor's geometry and the camera's model, the policy's choices,
scenarios, the bus messages and their topics, the Zenoh bus, security, launch files, stop
signals and the user-error family."""
