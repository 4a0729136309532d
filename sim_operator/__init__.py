"""A simulated operator: a person at a screen closing the loop through the sleeve's gestures."""
