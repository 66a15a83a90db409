"""The cell as configured: the records of config/cell.yaml."""
