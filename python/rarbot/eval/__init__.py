"""rarbot.eval"""
