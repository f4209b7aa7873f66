"""What every experiment shares: the stream loop and its settings, statistics, files."""
