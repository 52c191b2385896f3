"""pygame, imported without its start-up banner (the recorder's output is the dataset summary)."""

import os

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import pygame

__all__ = ["pygame"]
