"""Pictures and videos of scenes and episodes."""
