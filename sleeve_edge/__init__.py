"""Edge sleeve agent: sources, streaming DSP, windows, features, classifiers,
force and arm angles, and on-device decisions (seed 000 §II-III, §IV-B; seed 003)."""
