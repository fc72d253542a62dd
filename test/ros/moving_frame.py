#!/usr/bin/python3
"""Test helper: broadcasts tf frames 'tool' and 'probe' (children of 'world') moving along x,
as a gripper or an instrument tip would. x(t) = x0 + 0.1 sin(t) m, published at 50 Hz."""
import math

import rospy
from geometry_msgs.msg import TransformStamped
from tf2_msgs.msg import TFMessage

FRAMES = (('tool', 0.3, 0.0, 0.8), ('probe', 2.0, 0.0, 0.0))  # name, x0, y, z [m]


def main():
    rospy.init_node('moving_frame')
    pub = rospy.Publisher('/tf', TFMessage, queue_size=10)
    start = rospy.Time.now()
    rate = rospy.Rate(50)
    while not rospy.is_shutdown():
        now = rospy.Time.now()
        t = (now - start).to_sec()
        msg = TFMessage()
        for name, x0, y, z in FRAMES:
            tr = TransformStamped()
            tr.header.stamp = now
            tr.header.frame_id = 'world'
            tr.child_frame_id = name
            tr.transform.translation.x = x0 + 0.1 * math.sin(t)
            tr.transform.translation.y = y
            tr.transform.translation.z = z
            tr.transform.rotation.w = 1.0
            msg.transforms.append(tr)
        pub.publish(msg)
        try:
            rate.sleep()
        except rospy.ROSInterruptException:
            break


if __name__ == '__main__':
    main()
