"""splatwear.skin"""
