"""rarbot.buffer"""
