"""advdex_eval"""
