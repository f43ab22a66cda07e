"""Names of the ego map's channels, in storage order (docs/env.md, observation)."""

EGO_CHANNEL_NAMES = ("known_free", "unknown_free", "visits", "fov")
