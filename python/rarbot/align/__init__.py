"""rarbot.align"""
