"""A plugin of hostile strategies and a predictor that attack the tournament's judge."""
