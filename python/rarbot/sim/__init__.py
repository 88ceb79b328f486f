"""rarbot.sim"""
