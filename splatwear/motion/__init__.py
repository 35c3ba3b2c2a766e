"""splatwear.motion"""
