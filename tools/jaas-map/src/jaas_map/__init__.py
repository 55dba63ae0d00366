"""jaas_map"""
