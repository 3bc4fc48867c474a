"""Finds the packages: every one under tournament/, and the top-level built-in folders."""

from __future__ import annotations

from setuptools import find_packages, setup

BUILT_IN = ("strategies", "arenas")
"""Top-level folders that install as ``tournament.<folder>`` (see package-dir in pyproject)."""

packages = find_packages(include=["tournament", "tournament.*"])
for folder in BUILT_IN:
    packages += [f"tournament.{folder}"]
    packages += [f"tournament.{folder}.{sub}" for sub in find_packages(folder)]

setup(packages=packages)
