"""The agent runtime every service uses: Zenoh session settings, liveliness, a JSON
status queryable, guarded callbacks, timers, clean shutdown and rate-limited logging."""
