"""rarbot.runtime"""
