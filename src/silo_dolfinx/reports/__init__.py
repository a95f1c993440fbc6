"""Studies: measurements that the scripts run and the reports in docs/ come from."""
