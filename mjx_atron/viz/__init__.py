"""What a user watches: recordings for Foxglove, videos, pictures, exact replays."""
