"""The ceiling-camera GPS process (issue 5): not built yet."""
