"""The game itself: the arena, its rules, the moves a team may make and a match's record."""
