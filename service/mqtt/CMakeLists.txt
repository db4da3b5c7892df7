# The MQTT publisher (docs/guides/mqtt.md), and the broker connection (libmosquitto) that the
# Sparkplug B node shares.
toolpose_sink(mqtt
  SOURCES src/mqtt.cpp src/mqtt_client.cpp
  LIBS PkgConfig::MOSQUITTO)
