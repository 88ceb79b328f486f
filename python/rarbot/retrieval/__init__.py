"""rarbot.retrieval"""
