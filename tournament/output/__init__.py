"""Output: terminal renderings, figures, reports, the match viewer and the web view."""
