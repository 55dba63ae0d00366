"""Stores out to other toolkits' formats (``jaas-map export``)."""
