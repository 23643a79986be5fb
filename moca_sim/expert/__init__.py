"""The expert: symbolic plans, navigation search, low-level expansion and replay checks."""
