"""Playing a match: the strategy interface, the seats and sandbox, the two engines."""
