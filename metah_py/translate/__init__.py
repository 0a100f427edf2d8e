"""MissionLab (CDL/CNL) to .mh translation: mlab2mh."""
