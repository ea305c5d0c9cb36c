"""The ``marc`` command: one argparse program, its commands and their one-line errors.
"""
