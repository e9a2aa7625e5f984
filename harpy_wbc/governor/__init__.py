"""Reference governors: keep the references handed to the QP within what the constraints allow."""
