"""Puts the package (analysis/) on the path and names the tree's folders."""
import os
import sys

ANALYSIS = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SOURCE = os.path.dirname(ANALYSIS)
sys.path.insert(0, ANALYSIS)
