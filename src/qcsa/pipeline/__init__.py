"""The experiment plan, the cluster resource model and the study worlds (what the rule files enumerate)."""
