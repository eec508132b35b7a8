"""The ceiling-camera GPS: frames in (rendered, a real camera or a video file), every robot's
pose out, found from its three front LEDs (SPEC §7)."""
