# FPDE fault reaction: the action per fault class; the most drastic applicable one is taken.
# actions: emergency_stop, reconfiguration_request, reduced_speed (tolerant control), log_only
name: policy
joint: emergency_stop
link: reconfiguration_request
sensor: reduced_speed
modelling: log_only
