"""Pouring an amount: adaptation, preparation, the controller, the loop, the sequence, tuning."""
