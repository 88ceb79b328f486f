"""rarbot.weights"""
