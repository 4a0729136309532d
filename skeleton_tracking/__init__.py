"""Skeleton input (seed 001 §II): a person's arm joints in 3-D, to joint angles the arm mimics."""
