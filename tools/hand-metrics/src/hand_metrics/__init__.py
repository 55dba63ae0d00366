"""hand_metrics"""
