"""Seed 000's imitation system: grasp transfer to a found object, and the task supervisor."""
