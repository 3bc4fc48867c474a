"""The plugin host: hook specifications, the plugin manager and its registries."""
