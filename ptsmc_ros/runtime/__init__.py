"""What both node processes share: schema-driven parameters, the process life cycle, diagnostics."""
