"""An example tournament plugin: the zone-guard defender."""
