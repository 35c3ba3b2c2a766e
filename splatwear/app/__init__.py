"""splatwear.app"""
