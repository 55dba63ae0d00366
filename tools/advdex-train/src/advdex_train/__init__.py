"""advdex_train"""
