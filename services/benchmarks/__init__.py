"""The service's benchmarks: ``bench storage`` (what a generation's commit and the read queries cost on each
database) and ``bench api`` (a real server under concurrent clients). The world's and the ES's are in
worker/bench.py and services/run/bench.py."""
