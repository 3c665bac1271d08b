"""The analysis behind every table and figure of experiments/ and docs/.

loader reads results directories (one folder-name scheme), stats holds the
two-sample tests, plots the figure helpers; every other module is one table
or figure, run as `python3 -m scoe_analysis.<module>` with matplotlib and
numpy (Debian's /usr/bin/python3).
"""
