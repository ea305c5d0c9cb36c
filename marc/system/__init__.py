"""Operating-system helpers below every stage: child processes and files.

Imports no other marc package.
"""
