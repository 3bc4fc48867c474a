"""Hostile plugins: strategies that try to cheat the judge (loaded like a third party's)."""
