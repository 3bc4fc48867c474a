"""The built-in strategies; registered through the same hook as any third-party plugin."""
